#!/usr/bin/env bash
# Benchmarks svkit's pipelines against their PCL 1.13 peers and prints the
# tables of doc/benchmarks.md: one Markdown table per pipeline, medians of
# repetitions in which svkit and its peer run in one process, randomly
# interleaved, so that both see the same machine load.
#
#   stages    voxel grid, PCA and jet normals    vs VoxelGrid, NormalEstimation(OMP)   bench_pcl_peer
#   mesh      S1: reconstruct_lidar_frame        vs SupervoxelClustering (VCCS), and
#                                                   VoxelGrid + NormalEstimation + GP3  bench_pcl_mesh
#   segment   S2: segment_instances              vs SACSegmentation + SupervoxelClustering
#                                                   + LCCPSegmentation                  bench_pcl_segment
#   register  register_clouds, localize_instances vs FPFHEstimationOMP + SAC-IA + ICP  bench_pcl_register
#   capture   Velodyne decoding, `svkit mesh CAPTURE`  vs the sensor's real-time rate    bench_pcap
#             (no PCL peer: PCL's HDLGrabber only replays a capture in real time)
#
# Usage: scripts/bench.sh [PIPELINE...] [-- BENCHMARK_ARGS...]
#        scripts/bench.sh --tables-from DIR [PIPELINE...]
#   PIPELINE        any of stages mesh segment register capture (default: all, in that order)
#   BENCHMARK_ARGS  passed on to every benchmark binary
#   --tables-from   builds and runs nothing: prints the tables from the files of an
#                   earlier run in DIR (bench-PIPELINE*.json, bench-PIPELINE.machine)
# Environment: SVKIT_BENCH_BUILD  build folder (default build-bench); the JSON files
#                                 and machine lines of the run are written there
#              SVKIT_BENCH_REPS   repetitions of every pipeline (default per pipeline:
#                                 stages 15, mesh 9, segment 7, register 3, capture 5;
#                                 jet normals at most 3, about 2 s a run)
#              SVKIT_JOBS         build jobs (default 2)
#              SVKIT_BENCH_NICE   niceness of the benchmark runs, e.g. -15 on a shared
#                                 machine (negative values need root; default: unchanged)
#              SVKIT_BENCH_NEIGHBORS=1  with stages, also runs bench_neighbors (the
#                                 neighbour-search candidates of doc/stages.md)
# Needs Debian's libpcl-dev (headers in /usr/include/pcl-1.13) and libbenchmark-dev.
# PCL is a benchmark peer only (-DSVKIT_BENCH_PCL=ON), never a dependency of svkit.
set -euo pipefail
cd "$(dirname "$0")/.."

ALL=(stages mesh segment register capture)
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3

tables_from=""
if [ "${1:-}" = "--tables-from" ]; then
  [ $# -ge 2 ] || { echo "usage: scripts/bench.sh --tables-from DIR [PIPELINE...]" >&2; exit 2; }
  tables_from=$2
  shift 2
fi
pipelines=()
while [ $# -gt 0 ]; do
  case "$1" in
    --) shift; break ;;
    stages|mesh|segment|register|capture) pipelines+=("$1"); shift ;;
    -h|--help) sed -n '2,33p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench.sh: unknown pipeline '$1' (one of: ${ALL[*]}; benchmark arguments go after --)" >&2; exit 2 ;;
  esac
done
[ ${#pipelines[@]} -gt 0 ] || pipelines=("${ALL[@]}")
extra=("$@")

BUILD="${SVKIT_BENCH_BUILD:-build-bench}"
JOBS="${SVKIT_JOBS:-2}"
nice_cmd=()
[ -z "${SVKIT_BENCH_NICE:-}" ] || nice_cmd=(nice -n "$SVKIT_BENCH_NICE")

target_of() {
  case "$1" in
    stages) echo bench_pcl_peer ;;
    mesh) echo bench_pcl_mesh ;;
    segment) echo bench_pcl_segment ;;
    register) echo bench_pcl_register ;;
    capture) echo bench_pcap ;;
  esac
}

reps_of() {
  if [ -n "${SVKIT_BENCH_REPS:-}" ]; then echo "$SVKIT_BENCH_REPS"; return; fi
  case "$1" in
    stages) echo 15 ;;
    mesh) echo 9 ;;
    segment) echo 7 ;;
    register) echo 3 ;;
    capture) echo 5 ;;
  esac
}

load1() { cut -d' ' -f1 /proc/loadavg; }

# One line: CPUs available, the CPU model, the 1-minute load average before
# and after the run (the run itself adds up to its thread count).
machine_line() {
  local model
  model=$(sed -n 's/^model name[[:space:]]*:[[:space:]]*//p' /proc/cpuinfo | head -n 1)
  [ -n "$model" ] || model=$(uname -m)
  echo "machine: $(nproc) CPUs, $model; load average $1 before, $(load1) after the run"
}

# bench BINARY OUT.json REPS [ARGS...]: one benchmark run, medians to OUT.json.
bench() {
  local bin=$1 out=$2 reps=$3
  shift 3
  ${nice_cmd[@]+"${nice_cmd[@]}"} "$BUILD/bench/$bin" --benchmark_repetitions="$reps" \
    --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true \
    --benchmark_out="$out" --benchmark_out_format=json "$@" ${extra[@]+"${extra[@]}"} >/dev/null
}

run_pipeline() {
  local p=$1 reps before
  reps=$(reps_of "$p")
  before=$(load1)
  echo "bench.sh: $p ($(target_of "$p"), $reps repetitions)" >&2
  rm -f "$BUILD/bench-$p.json" "$BUILD/bench-$p-"*.json
  case "$p" in
    stages)
      bench bench_pcl_peer "$BUILD/bench-stages.json" "$reps" --benchmark_filter='-svkit_normals_jet'
      bench bench_pcl_peer "$BUILD/bench-stages-jet.json" "$(( reps < 3 ? reps : 3 ))" \
        --benchmark_filter='svkit_normals_jet'
      ;;
    mesh)
      bench bench_pcl_mesh "$BUILD/bench-mesh.json" "$reps" --benchmark_filter='svkit_mesh_(real|merged10)/|pcl_'
      ;;
    segment)
      bench bench_pcl_segment "$BUILD/bench-segment.json" "$reps"
      ;;
    register)
      bench bench_pcl_register "$BUILD/bench-register.json" "$reps" --benchmark_filter='lidar|pile'
      ;;
    capture)
      bench bench_pcap "$BUILD/bench-capture.json" "$reps"
      ;;
  esac
  machine_line "$before" >"$BUILD/bench-$p.machine"
}

# print_table PIPELINE MACHINE_LINE JSON...: the Markdown table of one pipeline.
print_table() {
  "$PY" - "$@" <<'EOF'
import json
import sys

pipeline, machine, paths = sys.argv[1], sys.argv[2], sys.argv[3:]

runs, single, context = {}, {}, {}
for path in paths:
    with open(path) as f:
        data = json.load(f)
    context = context or data.get("context", {})
    for b in data.get("benchmarks", []):
        if b.get("error_occurred"):
            print(f"warning: {b.get('run_name', b.get('name'))}: {b.get('error_message', 'error')}", file=sys.stderr)
            continue
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                runs[b["run_name"]] = b
        else:  # one repetition: no aggregates
            single.setdefault(b.get("run_name", b["name"]), b)
for name, b in single.items():
    if name not in runs:
        runs[name] = dict(b, repetitions=1)

# Parts Google Benchmark appends to a run name after the arguments.
def is_suffix(part):
    return part in ("real_time", "process_time", "manual_time") or \
        part.split(":")[0] in ("min_time", "min_warmup_time", "iterations", "repeats")

def find(name):
    """The median run of benchmark `name` (function name and arguments), or None."""
    if name is None:
        return None
    for key, b in runs.items():
        if key == name or (key.startswith(name + "/") and all(is_suffix(p) for p in key[len(name) + 1:].split("/"))):
            return b
    return None

UNIT = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}

def ms(b, key="real_time"):
    return b[key] * UNIT[b.get("time_unit", "ns")]

def t(x):
    if x is None:
        return "-"
    if x >= 100:
        return f"{x:,.0f}"
    return f"{x:.1f}" if x >= 10 else f"{x:.2f}"

def ratio(peer, ours):
    if peer is None or ours is None or ours <= 0:
        return "-"
    r = peer / ours
    return f"{r:.1f}" if r >= 10 else f"{r:.2f}"

def wall(name):
    b = find(name)
    return ms(b) if b else None

def counter(name, key):
    b = find(name)
    return b.get(key) if b else None

ncpu = context.get("num_cpus", "?")
if not machine:
    load = context.get("load_avg")
    load = " ".join(f"{x:.2f}" for x in load) if isinstance(load, list) else "?"
    machine = f"machine: {ncpu} CPUs, {context.get('mhz_per_cpu', '?')} MHz; load average {load} at the start"
def reps(b):
    return int(b.get("repetitions", 1) or 1)

jet = [find(f"svkit_normals_jet/threads:{x}") for x in (1, 0)] if pipeline == "stages" else []
jet = [b for b in jet if b]
rest = [b for b in runs.values() if b not in jet] or jet
note = ""
if jet and rest is not jet and reps(jet[0]) != max(map(reps, rest)):
    note = f" (jet normals: {reps(jet[0])})"
n = max(map(reps, rest)) if rest else 0
print(f"{machine}; " + (f"medians of {n} interleaved repetitions{note}" if n > 1 else "one repetition"))

def table(header, rows):
    print()
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(str(c) for c in row) + " |")

def have(*names):
    return any(find(n) for n in names if n)

if pipeline == "stages":
    print("input: data/lidar/251370668.pcd (HDL-32E, 69,088 points); 'all' threads = every CPU")
    rows = []
    for stage, ours, ot, peer, label, pt in [
        ("voxel grid, 0.2 m", "svkit_voxel_grid/threads:1", "1", "pcl_voxel_grid", "VoxelGrid", "1"),
        ("voxel grid, 0.2 m", "svkit_voxel_grid/threads:0", ncpu, "pcl_voxel_grid", "VoxelGrid", "1"),
        ("normals, PCA, k = 16", "svkit_normals_pca/threads:1", "1", "pcl_normals", "NormalEstimation", "1"),
        ("normals, PCA, k = 16", "svkit_normals_pca/threads:1", "1", "pcl_normals_omp/threads:1", "NormalEstimationOMP", "1"),
        ("normals, PCA, k = 16", "svkit_normals_pca/threads:0", ncpu, "pcl_normals_omp/threads:0", "NormalEstimationOMP", ncpu),
        ("normals, jet, k = 16", "svkit_normals_jet/threads:1", "1", None, "-", "-"),
        ("normals, jet, k = 16", "svkit_normals_jet/threads:0", ncpu, None, "-", "-"),
    ]:
        if have(ours, peer):
            rows.append((stage, label, f"{ot} / {pt}", t(wall(ours)), t(wall(peer)), ratio(wall(peer), wall(ours))))
    table(("stage", "PCL peer", "threads svkit / PCL", "svkit [ms]", "PCL [ms]", "PCL / svkit"), rows)

elif pipeline == "mesh":
    print("input: data/lidar/251370668.pcd (HDL-32E, 69,088 points), default LidarMeshParams; "
          "svkit = reconstruct_lidar_frame, voxels to mesh")
    rows = []
    for label, ours, ot, peer, pt in [
        ("VCCS alone (SupervoxelClustering)", "svkit_mesh_real/1", 1, "pcl_vccs", 1),
        ("VCCS alone (SupervoxelClustering)", "svkit_mesh_real/2", 2, "pcl_vccs", 1),
        ("VoxelGrid + NormalEstimation + GP3", "svkit_mesh_real/1", 1, "pcl_gp3/1", 1),
        ("VoxelGrid + NormalEstimationOMP + GP3", "svkit_mesh_real/2", 2, "pcl_gp3/2", 2),
    ]:
        if have(ours, peer):
            rows.append((label, f"{ot} / {pt}", t(wall(ours)), t(wall(peer)), ratio(wall(peer), wall(ours))))
    table(("PCL peer", "threads svkit / PCL", "svkit [ms]", "PCL [ms]", "PCL / svkit"), rows)
    growth = []
    for th in (1, 2):
        big, one = wall(f"svkit_mesh_merged10/{th}"), wall(f"svkit_mesh_real/{th}")
        if big is not None and one is not None:
            growth.append(f"{t(big)} ms on {th} thread{'s' if th > 1 else ''} = {big / one:.1f}x one frame")
    if growth:
        pts = counter("svkit_mesh_merged10/1", "points") or counter("svkit_mesh_merged10/2", "points")
        one_pts = counter("svkit_mesh_real/1", "points") or counter("svkit_mesh_real/2", "points")
        size = f" ({pts:,.0f} points, {pts / one_pts:.2f}x)" if pts and one_pts else ""
        print()
        print(f"ten frames merged{size}: " + "; ".join(growth))

elif pipeline == "segment":
    print("input: the mOSD scenes of data/tabletop, --voxel 0.0075 --seed 0.03; PCL: SACSegmentation + "
          "SupervoxelClustering + LCCPSegmentation, single-threaded; P / RR+ = mean precision / "
          "recognition rate with recall > 0.5 (score_segmentation, labels >= 10 are instances)")
    rows = []
    for scene in (16, 34, 57):
        peer = f"pcl_segment/scene:{scene}"
        for label, ours, ot in [
            ("defaults", f"svkit_segment/scene:{scene}/threads:1", 1),
            ("defaults", f"svkit_segment/scene:{scene}/threads:2", 2),
            ("--no-bridge", f"svkit_segment_no_bridge/scene:{scene}/threads:1", 1),
        ]:
            if not have(ours, peer):
                continue
            score = []
            for n in (ours, peer):
                p, rr = counter(n, "precision"), counter(n, "recognition")
                score.append(f"{p:.3f} / {rr:.2f}" if p is not None and rr is not None else "-")
            rows.append((f"test{scene}", label, f"{ot} / 1", t(wall(ours)), t(wall(peer)),
                         ratio(wall(peer), wall(ours)), score[0], score[1]))
    table(("scene", "svkit", "threads svkit / PCL", "svkit [ms]", "PCL [ms]", "PCL / svkit",
           "P / RR+ svkit", "P / RR+ PCL"), rows)

elif pipeline == "register":
    print("svkit: register_clouds / localize_instances; PCL: VoxelGrid + NormalEstimationOMP + "
          "FPFHEstimationOMP + SampleConsensusInitialAlignment + IterativeClosestPoint, same voxel and radii")

    def pose(n):
        tr, rot = counter(n, "trans_m"), counter(n, "rot_deg")
        return f"{100 * tr:.2f} cm, {rot:.3f}°" if tr is not None and rot is not None else "-"

    def pile(n):
        b = find(n)
        if not b or "good_all" not in b:
            return "-"
        s = f"{b['good_all']:.0f}/{b['parts']:.0f} parts ({b['good_visible']:.0f}/{b['visible']:.0f} seen > 30 %)"
        return s + (f", high rate {b['high_rate']:.2f}" if "high_rate" in b else "")

    rows = []
    for label, ours, ot, peer, score in [
        ("LiDAR pair 251371071 → 251370668, defaults", "svkit_register_lidar/1", 1, "pcl_register_lidar/2", pose),
        ("LiDAR pair 251371071 → 251370668, defaults", "svkit_register_lidar/2", 2, "pcl_register_lidar/2", pose),
        ("pile of 10 tees (synth_bin seed 1), ground-truth labels", "svkit_localize_pile/1", 1, "pcl_localize_pile/2", pile),
        ("pile of 10 tees (synth_bin seed 1), ground-truth labels", "svkit_localize_pile/2", 2, "pcl_localize_pile/2", pile),
    ]:
        if have(ours, peer):
            rows.append((label, f"{ot} / 2", t(wall(ours)), t(wall(peer)), ratio(wall(peer), wall(ours)),
                         score(ours), score(peer)))
    table(("case", "threads svkit / PCL", "svkit [ms]", "PCL [ms]", "PCL / svkit", "accuracy svkit",
           "accuracy PCL"), rows)
    print()
    print("accuracy: LiDAR, distance from data/lidar/T_251370668_from_251371071.txt; pile, parts within "
          "2 mm / 5° of the true pose modulo symmetry. PCL's SAC-IA draws with rand(): its accuracy varies.")

elif pipeline == "capture":
    print("input: a 100-frame HDL-32E capture of the two data/lidar frames, alternating (18,084 data packets, "
          "10 s of sensor time), written by bench_pcap; real time = the sensor's 1,808 data packets/s, 10 frames/s")
    SENSOR_FPS = 10.0  # 100 frames in 10 s of sensor time
    rows = []
    for label, name in [
        ("pcap records + UDP (`pcap_read_udp`)", "pcap_read_udp"),
        ("decoding, capture in memory (`velodyne_decode_memory`)", "velodyne_decode_memory"),
        ("decoding, from the file (`velodyne_decode_file`)", "velodyne_decode_file"),
    ]:
        b = find(name)
        if not b:
            continue
        pps = b.get("packets_per_s")
        rate = "-" if pps is None else (f"{pps / 1e6:.1f} M packets/s" if pps >= 1e6 else f"{pps / 1e3:,.0f} k packets/s")
        xrt = b.get("x_realtime")
        rows.append((label, 1, t(ms(b)), t(ms(b, "cpu_time")), rate, "-" if xrt is None else f"{xrt:,.0f}"))
    for th in (1, 2):
        name = f"svkit_mesh_capture/{th}"
        b = find(name)
        if not b:
            continue
        w = ms(b)
        fps = 100 / (w / 1000) if w > 0 else None
        cpu = b.get("child_cpu_ms_per_frame")
        rows.append(("`svkit mesh capture.pcap -o DIR --cut-angle 270 -q`, 100 frames", th, t(w),
                     t(100 * cpu) if cpu is not None else "-",
                     f"{t(fps)} frames/s" if fps else "-", ratio(fps, SENSOR_FPS)))
    table(("benchmark", "threads", "wall [ms]", "CPU [ms]", "throughput", "x real time"), rows)
    print()
    print("CPU: decoding, the benchmark thread's (its rates are per CPU second); svkit mesh, the program's "
          "user + system time over all its threads.")
EOF
}

if [ -z "$tables_from" ]; then
  targets=()
  for p in "${pipelines[@]}"; do targets+=("$(target_of "$p")"); done
  [ "${SVKIT_BENCH_NEIGHBORS:-0}" = "1" ] && targets+=(bench_neighbors)
  cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DSVKIT_BENCH_PCL=ON -DSVKIT_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" --target "${targets[@]}" -j "$JOBS" >&2
  for p in "${pipelines[@]}"; do run_pipeline "$p"; done
  dir=$BUILD
else
  dir=$tables_from
fi

first=1
for p in "${pipelines[@]}"; do
  files=()
  for f in "$dir/bench-$p.json" "$dir/bench-$p-"*.json; do [ -f "$f" ] && files+=("$f"); done
  if [ ${#files[@]} -eq 0 ]; then
    echo "bench.sh: no results for $p in $dir" >&2
    continue
  fi
  machine=""
  [ -f "$dir/bench-$p.machine" ] && machine=$(cat "$dir/bench-$p.machine")
  [ $first = 1 ] || echo
  first=0
  echo "### $p"
  echo
  print_table "$p" "$machine" "${files[@]}"
done
[ $first = 0 ] || exit 1

if [ -z "$tables_from" ] && [ "${SVKIT_BENCH_NEIGHBORS:-0}" = "1" ]; then
  echo
  ${nice_cmd[@]+"${nice_cmd[@]}"} "$BUILD/bench/bench_neighbors" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
    --benchmark_enable_random_interleaving=true ${extra[@]+"${extra[@]}"} | grep -E "median|Benchmark"
fi
