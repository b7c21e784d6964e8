"""Arrays out are views of the result's memory; C-contiguous float64 points
are read in place; other dtypes and layouts give the same result."""
import gc

import numpy as np
import pytest

import svkit


@pytest.fixture(scope="module")
def frame():
    return svkit.synth_lidar_frame(seed=5, azimuth_steps=600)


def test_result_arrays_are_views(frame):
    r = svkit.reconstruct_lidar_frame(frame.cloud)
    for name in ("point_supervoxel", "point_sharp", "point_class", "supervoxel_centres"):
        a, b = getattr(r, name), getattr(r, name)
        assert a.size > 0, name
        assert np.shares_memory(a, b), name
    mesh = r.mesh
    assert np.shares_memory(mesh.vertices, r.mesh.vertices)
    assert np.shares_memory(mesh.faces, r.mesh.faces)
    assert mesh.vertices.dtype == np.float64 and mesh.vertices.shape[1] == 3
    assert mesh.faces.dtype == np.uint32 and mesh.faces.shape[1] == 3
    props = mesh.vertex_properties
    assert np.array_equal(props["supervoxel_id"][: r.supervoxels], np.arange(r.supervoxels))


def test_cloud_arrays_are_views_and_writes_show(frame):
    c = frame.cloud
    pos = c.positions
    assert np.shares_memory(pos, c.positions) and pos.shape == (len(c), 3)
    assert np.shares_memory(c.labels, c.labels) and np.shares_memory(c.ring, c.ring)
    old = pos[0, 0]
    pos[0, 0] = 1234.5
    assert c.positions[0, 0] == 1234.5
    pos[0, 0] = old


def test_view_keeps_its_result_alive():
    r = svkit.reconstruct_lidar_frame(svkit.synth_lidar_frame(seed=2, azimuth_steps=400).cloud)
    labels, vertices = r.point_supervoxel, r.mesh.vertices
    expected_labels, expected_vertices = labels.copy(), vertices.copy()
    del r
    gc.collect()
    svkit.synth_lidar_frame(seed=3, azimuth_steps=400)  # reuse freed memory, if it were freed
    assert np.array_equal(labels, expected_labels)
    assert np.array_equal(vertices, expected_vertices)


def test_registration_pose_is_a_view():
    a = svkit.synth_bin(parts=2, image_width=160, image_height=120).cloud
    r = svkit.register_clouds(a, a, icp_only=True)
    assert np.shares_memory(r.transform, r.pose)
    assert r.transform.shape == (4, 4)


def test_float64_c_contiguous_is_read_in_place(frame):
    pts = np.ascontiguousarray(frame.cloud.positions)
    assert not svkit._points_copied(pts)
    assert not svkit._points_copied(frame.cloud)
    assert svkit._points_copied(pts.astype(np.float32))
    assert svkit._points_copied(np.asfortranarray(pts))
    assert svkit._points_copied(np.hstack([pts, pts])[:, :3])


def test_float32_strided_and_list_inputs_give_the_same_result(frame):
    pts = np.round(frame.cloud.positions, 2)  # float32-exact enough for a 0.2 m grid
    pts32 = pts.astype(np.float32).astype(np.float64)
    ref = svkit.voxel_grid(pts32, voxel_size=0.5)
    for variant in (pts32.astype(np.float32), np.asfortranarray(pts32), np.hstack([pts32, pts32])[:, :3],
                    pts32.tolist()):
        got = svkit.voxel_grid(variant, voxel_size=0.5)
        assert np.array_equal(got.counts, ref.counts)
        assert np.array_equal(got.point_to_voxel, ref.point_to_voxel)
    m64 = svkit.reconstruct_lidar_frame(pts32)
    m32 = svkit.reconstruct_lidar_frame(pts32.astype(np.float32))
    assert np.array_equal(m64.mesh.faces, m32.mesh.faces)


def test_point_cloud_from_arrays_copies():
    pos = np.random.default_rng(1).normal(size=(100, 3))
    c = svkit.PointCloud(pos, intensity=np.arange(100, dtype=np.float32), labels=np.arange(100))
    assert not np.shares_memory(c.positions, pos)
    assert np.array_equal(c.positions, pos)
    assert c.labels.dtype == np.int32 and c.labels[99] == 99
    assert "points=100" in repr(c)


def test_repr_gives_counts(frame):
    r = svkit.reconstruct_lidar_frame(frame.cloud)
    assert f"supervoxels={r.supervoxels}" in repr(r)
    assert f"faces={len(r.mesh.faces)}" in repr(r.mesh)
