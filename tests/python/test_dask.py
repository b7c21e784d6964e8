"""svkit.dask.map_frames on a LocalCluster of 2 worker processes: outputs equal
`svkit mesh` on each frame, a resumed run redoes only what is missing, a
corrupt frame is reported and the others are meshed."""
import json
import pathlib

import numpy as np
import pytest

import svkit
from svkit.dask import map_frames

distributed = pytest.importorskip("distributed")  # Debian python3-distributed (scripts/setup.sh)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frames")
    for seed in range(1, 7):
        f = svkit.synth_lidar_frame(seed=seed, azimuth_steps=600)
        svkit.write_point_cloud(folder / f"f{seed:02d}.pcd", f.cloud)
    return folder


def test_mesh_frames_equal_the_cli_and_resume(client, frames, cli, tmp_path):
    out = tmp_path / "out"
    files = sorted(frames.glob("*.pcd"))
    first = map_frames(files[:3], out, client=client)
    rows = first if isinstance(first, list) else first.to_dict("records")
    assert [r["status"] for r in rows] == ["done"] * 3

    # A run killed inside a frame leaves its mesh but no report: that frame is redone.
    (out / "f04.ply").write_bytes(b"partial")
    table = map_frames(frames, out, client=client)
    rows = table if isinstance(table, list) else table.to_dict("records")
    assert [r["frame"] for r in rows] == [f.stem for f in files]
    assert [r["status"] for r in rows] == ["skipped"] * 3 + ["done"] * 3

    cli("mesh", frames, "-o", "cli")
    for f in files:
        assert (out / f"{f.stem}.ply").read_bytes() == (tmp_path / "cli" / f"{f.stem}.ply").read_bytes(), f.stem
        rep = json.loads((out / f"{f.stem}.json").read_text())
        assert rep["status"] == "done" and rep["faces"] > 0
    again = map_frames(frames, out, client=client)
    again = again if isinstance(again, list) else again.to_dict("records")
    assert all(r["status"] == "skipped" for r in again)


def test_a_corrupt_frame_is_reported_and_the_others_go_on(client, frames, tmp_path):
    inputs = sorted(frames.glob("*.pcd"))[:3]
    bad = tmp_path / "broken.pcd"
    bad.write_bytes(b"# .PCD v0.7\nFIELDS x y z\nnot a header\n")
    table = map_frames([inputs[0], bad, inputs[1], inputs[2]], tmp_path / "out", client=client)
    rows = table if isinstance(table, list) else table.to_dict("records")
    assert [r["status"] for r in rows] == ["done", "failed", "done", "done"]
    assert "FormatError" in rows[1]["error"] and "broken.pcd" in rows[1]["error"]
    assert not (tmp_path / "out" / "broken.json").exists()


def test_segment_task_labels(client, tmp_path):
    pile = svkit.synth_bin(seed=1, parts=3, image_width=200, image_height=150)
    svkit.write_point_cloud(tmp_path / "pile.ply", pile.cloud)
    table = map_frames([tmp_path / "pile.ply"], tmp_path / "out", task="segment", client=client,
                       voxel_size=2.0, seed_size=8.0)
    rows = table if isinstance(table, list) else table.to_dict("records")
    assert rows[0]["status"] == "done"
    cloud = svkit.read_point_cloud(tmp_path / "pile.ply")
    expected = svkit.segment_instances(cloud, voxel_size=2.0, seed_size=8.0, viewpoint=cloud.sensor_origin or (0, 0, 0))
    got = np.loadtxt(tmp_path / "out" / "pile.txt", dtype=np.int32)
    assert np.array_equal(got, svkit.to_file_order(cloud, expected.labels, 0))


def test_bad_parameters_fail_before_any_frame(client, frames, tmp_path):
    with pytest.raises(svkit.InvalidArgument, match="unknown keyword 'voxel'"):
        map_frames(frames, tmp_path / "out", client=client, voxel=0.2)
    with pytest.raises(ValueError, match="task"):
        map_frames(frames, tmp_path / "out", task="render", client=client)


def write_capture(path, revolutions=3, step=17):
    """A classic pcap of HDL-32E data packets (Ethernet, IPv4, UDP port 2368):
    `revolutions` sweeps of firings `step` centidegrees apart, ranges varying
    smoothly with the laser and the azimuth."""
    import struct

    firings = []
    for k in range(revolutions * 36000 // step + 24):
        az = (k * step) % 36000
        ranges = [8.0 + 3.0 * np.sin(np.radians(az / 100.0) * 3.0) + 0.25 * laser for laser in range(32)]
        firings.append((az, ranges))
    out = [struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 1)]
    for p in range(len(firings) // 12):
        payload = b""
        for az, ranges in firings[12 * p: 12 * p + 12]:
            payload += struct.pack("<HH", 0xEEFF, az)
            payload += b"".join(struct.pack("<HB", int(r / 0.002), 100) for r in ranges)
        t_us = 553 * p  # one packet every 553 us (HDL-32E at 10 Hz)
        payload += struct.pack("<IBB", t_us, 0x37, 0x21)
        udp = struct.pack(">HHHH", 2368, 2368, 8 + len(payload), 0) + payload
        ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0, 0, 64, 17, 0, bytes([192, 168, 1, 201]),
                         bytes([255, 255, 255, 255])) + udp
        frame = b"\xff" * 6 + b"\x00\x01\x02\x03\x04\x05" + b"\x08\x00" + ip
        out.append(struct.pack("<IIII", 1_700_000_000 + t_us // 1_000_000, t_us % 1_000_000, len(frame), len(frame)))
        out.append(frame)
    pathlib.Path(path).write_bytes(b"".join(out))


def test_capture_frames_equal_the_cli(client, cli, tmp_path):
    write_capture(tmp_path / "cap.pcap")
    frames = list(svkit.capture_frames(tmp_path / "cap.pcap"))
    assert len(frames) >= 3 and all(len(f.cloud) > 0 for f in frames)
    assert [f.index for f in frames] == list(range(len(frames)))
    cli("mesh", "cap.pcap", "-o", "cli")
    table = map_frames(tmp_path / "cap.pcap", tmp_path / "out", client=client)
    rows = table if isinstance(table, list) else table.to_dict("records")
    assert [r["status"] for r in rows] == ["done"] * len(frames)
    names = sorted(p.name for p in (tmp_path / "cli").glob("*.ply"))
    assert names == [f"{i:06d}.ply" for i in range(len(frames))]
    for name in names:
        assert (tmp_path / "out" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
