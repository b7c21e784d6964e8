"""Each Python call gives what the svkit command gives on the same input: the
same mesh bytes, the same labels, the same figures, the same pose."""
import json

import numpy as np

import svkit

TIMING = {"timing_ms", "wall_ms", "threads", "svkit_version"}


def read_columns(path, column=0):
    return np.loadtxt(path, dtype=np.int64, usecols=column, ndmin=1)


def assert_same_figures(py, cli, keys):
    for k in keys:
        assert py[k] == cli[k], f"{k}: python {py[k]!r}, cli {cli[k]!r}"


def test_mesh_bytes_labels_and_report(data, cli, tmp_path):
    frame = data / "lidar" / "251370668.pcd"
    cli("mesh", frame, "-o", "cli.ply", "--report", "cli.json", "--supervoxels", "cli.txt")
    cloud = svkit.read_point_cloud(frame)
    r = svkit.reconstruct_lidar_frame(cloud, sensor=cloud.sensor_origin or (0, 0, 0))
    svkit.write_mesh(tmp_path / "py.ply", r.mesh)
    assert (tmp_path / "py.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()
    ids = svkit.to_file_order(cloud, r.point_supervoxel, -1)
    assert np.array_equal(ids, read_columns(tmp_path / "cli.txt", 0))
    report = json.loads((tmp_path / "cli.json").read_text())
    d = r.to_dict()
    same = [k for k in d if k not in TIMING and k != "params"]
    assert set(same) <= set(report), set(same) - set(report)
    assert_same_figures(d, report, same)
    params = dict(report["params"])
    assert {k: v for k, v in d["params"].items() if k != "sensor"} == params


def test_mesh_options_as_keywords(data, cli, tmp_path):
    frame = data / "lidar" / "251371071.pcd"
    cli("mesh", frame, "-o", "cli.ply", "--voxel", "0.25", "--seed", "1.5", "--max-edge", "3", "--projection", "xy")
    cloud = svkit.read_point_cloud(frame)
    r = svkit.reconstruct_lidar_frame(cloud, voxel_size=0.25, seed_size=1.5, max_edge=3.0, projection="xy",
                                      sensor=cloud.sensor_origin or (0, 0, 0))
    svkit.write_mesh(tmp_path / "py.ply", r.mesh)
    assert (tmp_path / "py.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()


def test_segment_labels_report_and_score(data, cli, tmp_path):
    scene = data / "tabletop" / "test57.pcd"
    cli("segment", scene, "-o", "cli.ply", "--labels", "cli.txt", "--voxel", "0.0075", "--seed", "0.03",
        "--report", "cli.json")
    cloud = svkit.read_point_cloud(scene)
    r = svkit.segment_instances(cloud, voxel_size=0.0075, seed_size=0.03, viewpoint=cloud.sensor_origin or (0, 0, 0))
    labels = svkit.to_file_order(cloud, r.labels, 0)
    assert np.array_equal(labels, read_columns(tmp_path / "cli.txt"))
    report = json.loads((tmp_path / "cli.json").read_text())
    d = r.to_dict()
    same = [k for k in d if k not in TIMING and k != "params"]
    assert set(same) <= set(report), set(same) - set(report)
    assert_same_figures(d, report, same)

    evaluated = json.loads(cli("eval", "--gt", scene, "--pred", "cli.txt", "--background-below", "10", "--json"))
    gt = svkit.to_file_order(cloud, cloud.labels, 0)  # NaN points: background on both sides, as svkit eval
    s = svkit.score_segmentation(gt, labels, background_below=10).to_dict()
    keys = [k for k in s if k != "instances"]
    assert_same_figures(s, evaluated, keys)
    assert s["instances"] == evaluated["instances"]


def test_register_pose(data, cli, tmp_path):
    source, target = data / "lidar" / "251371071.pcd", data / "lidar" / "251370668.pcd"
    cli("register", source, target, "-o", "T.txt", "--report", "cli.json")
    s, t = svkit.read_point_cloud(source), svkit.read_point_cloud(target)
    r = svkit.register_clouds(s, t, source_viewpoint=s.sensor_origin or (0, 0, 0),
                              target_viewpoint=t.sensor_origin or (0, 0, 0))
    assert r.success
    assert np.array_equal(r.transform, np.loadtxt(tmp_path / "T.txt"))  # %.17g: the exact doubles
    report = json.loads((tmp_path / "cli.json").read_text())
    d = r.to_dict()
    for k in ("success", "fitness_mse", "inlier_fraction", "source_keypoints", "target_keypoints", "sac_ia", "icp"):
        assert d[k] == report[k], k


def test_synth_frames_and_localize(data, cli, tmp_path):
    cli("synth", "lidar", "--seed", "3", "-o", "cli.pcd")
    f = svkit.synth_lidar_frame(seed=3)
    svkit.write_point_cloud(tmp_path / "py.pcd", f.cloud)
    assert (tmp_path / "py.pcd").read_bytes() == (tmp_path / "cli.pcd").read_bytes()

    cli("synth", "bin", "--part", "elbow", "--seed", "2", "--parts", "4", "-o", "pile.ply", "--labels", "gt.txt",
        "--template", "part.ply")
    pile = svkit.synth_bin(part="elbow", seed=2, parts=4)
    svkit.write_point_cloud(tmp_path / "py_pile.ply", pile.cloud)
    assert (tmp_path / "py_pile.ply").read_bytes() == (tmp_path / "pile.ply").read_bytes()

    out = json.loads(
        (cli("localize", "pile.ply", "--labels", "gt.txt", "--template", "part.ply", "-o", "poses.json"),
         (tmp_path / "poses.json").read_text())[1])
    scene = svkit.read_point_cloud(tmp_path / "pile.ply")
    part = svkit.sample_mesh_points(svkit.read_mesh(tmp_path / "part.ply"), 50000)
    labels = read_columns(tmp_path / "gt.txt")
    # The CLI's --normals auto: outward normals when the file stores no sensor position (a PLY).
    r = svkit.localize_instances(scene, labels, part, viewpoint=scene.sensor_origin or (0, 0, 0),
                                 segment_normals="viewpoint" if scene.sensor_origin else "outward")
    got = [i.to_dict() for i in r.instances]
    assert len(got) == len(out["instances"])
    for g, c in zip(got, out["instances"]):
        assert g["label"] == c["label"] and g["success"] == c["success"]
        assert g["pose"] == c["pose"] and g["fitness_mse"] == c["fitness_mse"]
