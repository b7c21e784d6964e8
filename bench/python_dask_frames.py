#!/usr/bin/env python3
"""svkit.dask.map_frames frames/s on a LocalCluster of 1 and 2 worker
processes (1 thread each) against `svkit mesh FOLDER -o OUT` in one process
(--threads 1 and 2), on the same frames in the same run.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_dask_frames.py --build build \\
        --frames ../shared/data/nuscenes_seq/clouds [--runs 3]

Each figure is the median over --runs runs into a fresh output folder; the
cluster is started before the timing (its start-up is not counted), the
frames are read by the workers.
"""
import argparse
import pathlib
import shutil
import statistics
import subprocess
import tempfile
import time

import distributed

from svkit.dask import map_frames

ROOT = pathlib.Path(__file__).resolve().parents[1]


def timed(fn, runs, scratch):
    times = []
    for i in range(runs):
        out = scratch / f"out{i}"
        t = time.perf_counter()
        fn(out)
        times.append(time.perf_counter() - t)
        shutil.rmtree(out)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--frames", default=str(ROOT.parent / "shared" / "data" / "nuscenes_seq" / "clouds"))
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    frames = sorted(pathlib.Path(a.frames).glob("*.pcd"))
    cli = pathlib.Path(a.build) / "bin" / "svkit"
    with tempfile.TemporaryDirectory() as tmp:
        scratch = pathlib.Path(tmp)
        print(f"{len(frames)} frames from {a.frames}, median of {a.runs} runs")
        for threads in (1, 2):
            s = timed(lambda out: subprocess.run([str(cli), "mesh", a.frames, "-o", str(out), "--threads",
                                                  str(threads), "-q"], check=True), a.runs, scratch)
            print(f"svkit mesh, one process, --threads {threads}: {s:.2f} s = {len(frames) / s:.2f} frames/s")
        for workers in (1, 2):
            with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cluster, distributed.Client(cluster) as client:
                def run(out):
                    rows = map_frames(frames, out, client=client)
                    rows = rows if isinstance(rows, list) else rows.to_dict("records")
                    assert all(r["status"] == "done" for r in rows), rows
                s = timed(run, a.runs, scratch)
            print(f"map_frames, {workers} worker process(es) x 1 thread: {s:.2f} s = {len(frames) / s:.2f} frames/s")


if __name__ == "__main__":
    main()
