#!/usr/bin/env bash
# Benchmarks svkit's preprocessing stages against PCL 1.13 on the HDL-32E frame
# data/lidar/251370668.pcd (69,088 points), in one process with the runs of
# both libraries randomly interleaved, and prints the table of
# doc/benchmarks.md (medians over the repetitions).
#
# Usage: scripts/bench.sh [extra benchmark arguments]
# Environment: SVKIT_BENCH_BUILD (build folder, default build-bench),
#              SVKIT_BENCH_REPS (repetitions, default 15), SVKIT_JOBS (build jobs, default 2),
#              SVKIT_BENCH_NEIGHBORS=1 also runs bench_neighbors (the neighbour-search candidates).
# Needs Debian's libpcl-dev (headers in /usr/include/pcl-1.13) and libbenchmark-dev.
set -euo pipefail
cd "$(dirname "$0")/.."

BUILD="${SVKIT_BENCH_BUILD:-build-bench}"
REPS="${SVKIT_BENCH_REPS:-15}"
JOBS="${SVKIT_JOBS:-2}"

cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DSVKIT_BENCH_PCL=ON -DSVKIT_BUILD_TESTS=OFF >/dev/null
cmake --build "$BUILD" --target bench_pcl_peer bench_neighbors -j "$JOBS"

OUT="$BUILD/bench_stages.json"
# Jet normals take ~1.5 s a run: fewer repetitions, same process.
"$BUILD/bench/bench_pcl_peer" --benchmark_filter='-svkit_normals_jet' \
  --benchmark_repetitions="$REPS" --benchmark_enable_random_interleaving=true \
  --benchmark_report_aggregates_only=true --benchmark_out="$OUT" --benchmark_out_format=json "$@" >/dev/null
"$BUILD/bench/bench_pcl_peer" --benchmark_filter='svkit_normals_jet' \
  --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_out="$BUILD/bench_jet.json" --benchmark_out_format=json "$@" >/dev/null

python3 - "$OUT" "$BUILD/bench_jet.json" "$REPS" <<'EOF'
import json, sys

runs = {}
context = None
for path in sys.argv[1:3]:
    with open(path) as f:
        data = json.load(f)
    context = context or data["context"]
    for b in data["benchmarks"]:
        if b.get("aggregate_name") == "median":
            runs[b["run_name"]] = b

def ms(name, key="real_time"):
    b = runs[name + "/real_time"]
    assert b["time_unit"] == "ms"
    return b[key]

rows = [
    # stage, svkit run, svkit threads, PCL run, PCL label, PCL threads
    ("voxel_grid 0.2 m", "svkit_voxel_grid/threads:1", 1, "pcl_voxel_grid", "VoxelGrid", 1),
    ("voxel_grid 0.2 m", "svkit_voxel_grid/threads:0", "all", "pcl_voxel_grid", "VoxelGrid", 1),
    ("normals PCA k=16", "svkit_normals_pca/threads:1", 1, "pcl_normals", "NormalEstimation", 1),
    ("normals PCA k=16", "svkit_normals_pca/threads:1", 1, "pcl_normals_omp/threads:1", "NormalEstimationOMP", 1),
    ("normals PCA k=16", "svkit_normals_pca/threads:0", "all", "pcl_normals_omp/threads:0", "NormalEstimationOMP", "all"),
]
hw = context.get("num_cpus", "?")
print(f"host: {hw} CPUs, {context.get('mhz_per_cpu', '?')} MHz; load average {context.get('load_avg', '?')}; "
      f"'all' = {hw} threads; medians of {sys.argv[3]} interleaved repetitions")
print()
print("| stage | input | svkit median [ms] (cpu) | PCL median [ms] (cpu) | ratio PCL/svkit (cpu) | threads svkit / PCL |")
print("|---|---|---|---|---|---|")
for stage, ours, ot, peer, label, pt in rows:
    a, ac = ms(ours), ms(ours, "cpu_time")
    b, bc = ms(peer), ms(peer, "cpu_time")
    ratio_cpu = f"{bc / ac:.2f}" if ot == 1 and pt == 1 else "n/a"
    print(f"| {stage} | HDL-32E, 69,088 pts | {a:.2f} ({ac:.2f}) | {label}: {b:.2f} ({bc:.2f}) | "
          f"**{b / a:.2f}** ({ratio_cpu}) | {ot} / {pt} |")
for t, label in (("1", 1), ("0", "all")):
    name = f"svkit_normals_jet/threads:{t}"
    if name + "/real_time" in runs:
        print(f"| normals jet k=16 (reference) | HDL-32E, 69,088 pts | {ms(name):.1f} ({ms(name, 'cpu_time'):.1f}) | - | - | {label} / - |")
print()
print("cpu = CPU time of the calling thread only (Google Benchmark); for multi-threaded runs only the wall time is comparable.")
EOF

if [ "${SVKIT_BENCH_NEIGHBORS:-0}" = "1" ]; then
  "$BUILD/bench/bench_neighbors" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
    --benchmark_enable_random_interleaving=true | grep -E "median|Benchmark"
fi
