#!/usr/bin/env python3
"""Python call overhead of svkit.reconstruct_lidar_frame on one frame against
the C++ call, in the same run.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_overhead.py --build build [--runs 30]

- C++: bench_mesh's svkit_mesh_real/1 (reconstruct_lidar_frame on
  data/lidar/251370668.pcd, 1 thread; Google Benchmark, median of --runs
  repetitions).
- Python: the same call through svkit, 1 thread, median of --runs calls, with
  the PointCloud read by svkit.read_point_cloud (no copy) and with an (N, 3)
  float64 array of the same positions (copied into a PointCloud); and, per
  call, the wall time minus the library's own timing_ms.total of that call.
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import time

import numpy as np

import svkit

ROOT = pathlib.Path(__file__).resolve().parents[1]


def cxx_median_ms(build, runs):
    out = subprocess.run(
        [str(pathlib.Path(build) / "bench" / "bench_mesh"), "--benchmark_filter=^svkit_mesh_real/1/",
         f"--benchmark_repetitions={runs}", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    times = [b["real_time"] for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
    return statistics.median(times), len(times)


def python_runs(points, runs):
    wall, inside = [], []
    svkit.reconstruct_lidar_frame(points, threads=1)  # warm-up, as Google Benchmark's first iterations
    for _ in range(runs):
        t = time.perf_counter()
        r = svkit.reconstruct_lidar_frame(points, threads=1)
        wall.append((time.perf_counter() - t) * 1e3)
        inside.append(r.to_dict()["timing_ms"]["total"])
    return wall, inside


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--runs", type=int, default=30)
    a = ap.parse_args()
    cloud = svkit.read_point_cloud(ROOT / "data" / "lidar" / "251370668.pcd")
    array = np.array(cloud.positions)
    cxx, n = cxx_median_ms(a.build, a.runs)
    wall_c, inside_c = python_runs(cloud, a.runs)
    wall_a, inside_a = python_runs(array, a.runs)
    med = statistics.median
    print(f"frame: data/lidar/251370668.pcd, {len(cloud)} points, 1 thread, {a.runs} runs each")
    print(f"C++ bench_mesh svkit_mesh_real/1 median: {cxx:.2f} ms ({n} repetitions)")
    print(f"Python, PointCloud input, median wall:  {med(wall_c):.2f} ms = {med(wall_c) / cxx:.3f} x C++; "
          f"median wall - timing_ms.total: {med([w - i for w, i in zip(wall_c, inside_c)]):.3f} ms")
    print(f"Python, (N, 3) float64 input, median wall: {med(wall_a):.2f} ms = {med(wall_a) / cxx:.3f} x C++; "
          f"median wall - timing_ms.total: {med([w - i for w, i in zip(wall_a, inside_a)]):.3f} ms")


if __name__ == "__main__":
    main()
