"""Two Python threads at once, and worker processes (fork and spawn), give the
results of a single sequential call."""
import multiprocessing
import threading

import numpy as np
import pytest

import svkit


def mesh_faces(seed):
    f = svkit.synth_lidar_frame(seed=seed, azimuth_steps=700)
    return svkit.reconstruct_lidar_frame(f.cloud, sensor=f.cloud.sensor_origin, threads=1).mesh.faces.copy()


def segment_labels(seed):
    pile = svkit.synth_bin(seed=seed, parts=3, image_width=200, image_height=150)
    return svkit.segment_instances(pile.cloud, voxel_size=2.0, seed_size=8.0).labels.copy()


def test_two_threads_at_once():
    expected = {s: (mesh_faces(s), segment_labels(s)) for s in (1, 2)}
    results, errors = {}, []
    barrier = threading.Barrier(2)

    def work(seed):
        try:
            barrier.wait()
            for _ in range(3):
                results.setdefault(seed, []).append((mesh_faces(seed), segment_labels(seed)))
        except Exception as e:  # reported below, not lost in the thread
            errors.append(e)

    threads = [threading.Thread(target=work, args=(s,)) for s in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for seed, runs in results.items():
        assert len(runs) == 3
        for faces, labels in runs:
            assert np.array_equal(faces, expected[seed][0])
            assert np.array_equal(labels, expected[seed][1])


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_worker_processes(method):
    ctx = multiprocessing.get_context(method)
    with ctx.Pool(2) as pool:
        got = pool.map(mesh_faces, [1, 2, 3])
    for seed, faces in zip([1, 2, 3], got):
        assert np.array_equal(faces, mesh_faces(seed))
