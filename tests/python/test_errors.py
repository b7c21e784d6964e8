"""Bad input gives a clear svkit exception naming the problem, never a crash."""
import numpy as np
import pytest

import svkit


def test_exception_kinds():
    assert issubclass(svkit.InvalidArgument, ValueError) and issubclass(svkit.InvalidArgument, svkit.Error)
    assert issubclass(svkit.IoError, OSError) and issubclass(svkit.FormatError, svkit.IoError)
    assert issubclass(svkit.AlgorithmError, svkit.Error) and issubclass(svkit.Cancelled, svkit.Error)


@pytest.mark.parametrize("bad", [np.zeros((4, 2)), np.zeros(12), np.zeros((2, 3, 3)), np.zeros((4, 3), dtype=np.int64),
                                 np.zeros((4, 3), dtype=np.float16), "points", [[1, 2], [3, 4]]])
def test_wrong_shape_or_dtype(bad):
    for call in (svkit.voxel_grid, svkit.estimate_normals, svkit.reconstruct_lidar_frame, svkit.segment_instances):
        with pytest.raises(svkit.InvalidArgument, match="expected an \\(N, 3\\) float32 or float64 array"):
            call(bad)


def test_nan_rows_are_named():
    pts = np.random.default_rng(0).normal(size=(50, 3))
    pts[7, 2] = np.nan
    with pytest.raises(svkit.InvalidArgument, match="row 7 is not finite"):
        svkit.reconstruct_lidar_frame(pts)
    pts[7, 2] = np.inf
    with pytest.raises(svkit.InvalidArgument, match="row 7"):
        svkit.fit_plane_ransac(pts.astype(np.float32))


def test_empty_input_gives_the_documented_empty_results():
    empty = np.zeros((0, 3))
    r = svkit.reconstruct_lidar_frame(empty)
    assert len(r.mesh.vertices) == 0 and len(r.mesh.faces) == 0 and r.points == 0
    s = svkit.segment_instances(empty, voxel_size=0.01)
    assert s.instances == 0 and len(s.labels) == 0
    assert len(svkit.voxel_grid(empty)) == 0


def test_unknown_keyword_names_the_valid_ones():
    with pytest.raises(svkit.InvalidArgument) as e:
        svkit.reconstruct_lidar_frame(np.zeros((0, 3)), voxelsize=0.2)
    assert "unknown keyword 'voxelsize'" in str(e.value)
    for name in ("voxel_size", "seed_size", "max_edge", "threads", "progress"):
        assert name in str(e.value), name
    with pytest.raises(svkit.InvalidArgument, match="ambiguous.*seeds.min_voxels.*sharp.min_voxels"):
        svkit.reconstruct_lidar_frame(np.zeros((0, 3)), min_voxels=3)
    with pytest.raises(svkit.InvalidArgument, match="unknown keyword 'bogus'"):
        svkit.reconstruct_lidar_frame(np.zeros((0, 3)), seeds={"bogus": 1})


def test_nested_keywords_flat_and_as_dict_agree():
    f = svkit.synth_lidar_frame(seed=4, azimuth_steps=500).cloud
    a = svkit.reconstruct_lidar_frame(f, seed_size=1.5, sharp={"min_voxels": 6})
    b = svkit.reconstruct_lidar_frame(f, seeds={"seed_size": 1.5}, sharp={"min_voxels": 6})
    assert np.array_equal(a.mesh.faces, b.mesh.faces)
    assert a.to_dict()["params"]["seeds"]["seed_size"] == 1.5
    assert a.to_dict()["params"]["sharp"]["min_voxels"] == 6


@pytest.mark.parametrize("kw,match", [
    ({"voxel_size": -1.0}, "voxel"),            # the C++ validate()
    ({"voxel_size": "big"}, "voxel_size: expected a number"),
    ({"normal_k": 2.5}, "normal_k: expected an integer"),
    ({"sensor": (0, 0)}, "sensor: expected 3 numbers"),
    ({"projection": "cylinder"}, "one of 'spherical', 'xy'"),
    ({"split_nonmanifold_vertices": 1}, "True or False"),
    ({"threads": -1}, "threads"),
    ({"progress": 3}, "progress: expected a callable"),
])
def test_bad_parameter_values(kw, match):
    with pytest.raises(svkit.InvalidArgument, match=match):
        svkit.reconstruct_lidar_frame(np.zeros((0, 3)), **kw)


def test_file_errors(tmp_path):
    with pytest.raises(svkit.IoError, match="missing.pcd"):
        svkit.read_point_cloud(tmp_path / "missing.pcd")
    bad = tmp_path / "bad.pcd"
    bad.write_bytes(b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\n"
                    b"HEIGHT 1\nPOINTS 10\nDATA binary\n\x00\x01")
    with pytest.raises(svkit.FormatError, match="bad.pcd"):
        svkit.read_point_cloud(bad)
    with pytest.raises(svkit.InvalidArgument):
        svkit.read_point_cloud(tmp_path / "x.unknown")
    with pytest.raises(svkit.IoError):
        svkit.write_mesh(tmp_path / "no" / "such" / "dir.ply", svkit.TriangleMesh(np.zeros((3, 3)), [[0, 1, 2]]))
    with pytest.raises(svkit.InvalidArgument, match="refers to vertex 5"):
        svkit.TriangleMesh(np.zeros((3, 3)), [[0, 1, 5]])


def test_progress_cancels_and_reports():
    f = svkit.synth_lidar_frame(seed=1, azimuth_steps=500).cloud
    seen = []
    svkit.reconstruct_lidar_frame(f, progress=lambda x: seen.append(x) or True)
    assert seen and all(0.0 <= x <= 1.0 for x in seen) and seen == sorted(seen)
    with pytest.raises(svkit.Cancelled):
        svkit.reconstruct_lidar_frame(f, progress=lambda x: False)

    class Stop(Exception):
        pass

    def boom(x):
        raise Stop("from the callback")

    with pytest.raises(Stop, match="from the callback"):
        svkit.segment_instances(svkit.synth_bin(parts=2, image_width=160, image_height=120).cloud, progress=boom)


def test_label_lengths_must_agree():
    with pytest.raises(svkit.InvalidArgument):
        svkit.score_segmentation(np.zeros(5, dtype=np.int32), np.zeros(4, dtype=np.int32))
    with pytest.raises(svkit.InvalidArgument, match="1-D integer array"):
        svkit.score_segmentation(np.zeros(5), np.zeros(5))


def test_help_lists_every_parameter_with_its_default():
    doc = svkit.reconstruct_lidar_frame.__doc__
    for name in ("voxel_size = 0.2", "seed_size = 1.0", "max_edge = 3.5", "max_slope_deg = 15.0", "threads:",
                 "progress:", "[m]"):
        assert name in doc, name
    assert "plane_threshold = 1.0" in svkit.segment_instances.__doc__
