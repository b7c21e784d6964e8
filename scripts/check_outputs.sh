#!/usr/bin/env bash
# Proves that a change leaves svkit's outputs as they were: builds the program
# of commit REF in a temporary folder, runs every command (info, convert,
# filter, normals, mesh, stats, render, synth, segment, eval, register,
# localize, and a Velodyne capture through info/convert/mesh) on the files in
# data/ with that build and with the working tree's build, and compares every
# file written, the standard output and error, and the exit code. Timing
# fields of the JSON reports (keys ending in `ms`, `timing_ms` blocks) and
# millisecond figures in the summary lines are left out of the comparison.
#
# Usage: scripts/check_outputs.sh REF [BUILD_DIR]
#   REF        any commit (e.g. HEAD, main~3)
#   BUILD_DIR  the working tree's build (default build/); its `svkit_cli`
#              target is brought up to date first
# Exit 0 when nothing differs, 1 when something does (each difference is
# listed), 2 on a usage or build failure. SVKIT_KEEP=1 keeps the temporary
# folder (its path is printed) to look at the outputs. SVKIT_REF_BIN=PATH
# uses an svkit program already built from REF instead of building it.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ $# -lt 1 || $# -gt 2 ]]; then
  sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
ref=$1
new_build=$(cd "$root" && realpath -m "${2:-build}")
jobs=${SVKIT_JOBS:-$(nproc)}
work=$(mktemp -d "${TMPDIR:-/tmp}/svkit-check.XXXXXX")
if [[ ${SVKIT_KEEP:-0} == 1 ]]; then
  echo "outputs kept in $work"
else
  trap 'rm -rf "$work"' EXIT
fi

# ------------------------------------------------------------------ builds
rev=$(git -C "$root" rev-parse --verify "$ref^{commit}") || exit 2
echo "reference: $ref ($rev)"
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
if [[ -n ${SVKIT_REF_BIN:-} ]]; then
  ref_bin=$(realpath "$SVKIT_REF_BIN")
else
  mkdir -p "$work/ref-src"
  git -C "$root" archive "$rev" | tar -x -C "$work/ref-src"
  cmake -S "$work/ref-src" -B "$work/ref-build" -DCMAKE_BUILD_TYPE=Release -DSVKIT_BUILD_TESTS=OFF \
    -DSVKIT_BUILD_BENCH=OFF "${launcher[@]}" >"$work/ref-cmake.log" 2>&1 ||
    { cat "$work/ref-cmake.log"; exit 2; }
  cmake --build "$work/ref-build" --target svkit_cli -j "$jobs" >"$work/ref-build.log" 2>&1 ||
    { tail -50 "$work/ref-build.log"; exit 2; }
  ref_bin=$work/ref-build/bin/svkit
fi
if [[ ! -f $new_build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$new_build" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >"$work/new-cmake.log" 2>&1 ||
    { cat "$work/new-cmake.log"; exit 2; }
fi
cmake --build "$new_build" --target svkit_cli -j "$jobs" >"$work/new-build.log" 2>&1 ||
  { tail -50 "$work/new-build.log"; exit 2; }
new_bin=$new_build/bin/svkit
lib_dir=$(dirname "$(find "$new_build" -name 'libsvkit.so*' -print -quit)")

# A 12-revolution HDL-32E capture of the two shipped frames (no capture is
# shipped), made once with the working tree's library and read by both.
D=$root/data
g++ -std=c++20 -O1 -I"$root/include" -isystem /usr/include/eigen3 "$root/scripts/make_capture.cpp" \
  -L"$lib_dir" -lsvkit -Wl,-rpath,"$lib_dir" -o "$work/make_capture" || exit 2
"$work/make_capture" "$work/capture.pcap" 12 "$D/lidar/251370668.pcd" "$D/lidar/251371071.pcd" || exit 2
CAP=$work/capture.pcap

# ---------------------------------------------------------------- commands
# One command per line: NAME ARGS... (run in the output folder, so relative
# output paths land there; later lines read what earlier lines wrote).
commands() {
  cat <<EOF
info_pcd          info $D/lidar/251370668.pcd
info_pcd_json     info $D/tabletop/test34.pcd --json
info_reg_json     info $D/registration/chef.pcd --json
info_capture      info $CAP --json
convert_ply       convert $D/lidar/251370668.pcd frame.ply
convert_ascii     convert $D/tabletop/test34.pcd test34_ascii.pcd --encoding ascii
convert_xyz       convert $D/registration/bun0.pcd bunny.xyz
convert_back      convert frame.ply frame_back.pcd
convert_capture   convert $CAP -o frames --format pcd --report frames.json
filter_table      filter $D/tabletop/test34.pcd -o objects.pcd --remove-plane 0.01 --sor 6,1.0 --voxel 0.005 --report filter.json
filter_lidar      filter $D/lidar/251370668.pcd -o frame_20cm.pcd --radius-outliers 0.5,2 --voxel 0.2 --report filter_lidar.json
normals_pca       normals $D/lidar/251370668.pcd -o frame_normals.pcd --k 16 --viewpoint 0,0,0
normals_jet       normals $D/tabletop/test34.pcd -o test34_normals.ply --method jet --k 24 --radius 0.02
mesh_a            mesh $D/lidar/251370668.pcd -o a.ply --report a.json --supervoxels a.txt
mesh_b            mesh $D/lidar/251371071.pcd -o b.off --report b.json --supervoxels b.txt --voxel 0.25 --seed 1.2
mesh_b_obj        mesh $D/lidar/251371071.pcd -o b.obj --projection xy --max-edge 1.5
mesh_batch        mesh $D/lidar/251370668.pcd $D/lidar/251371071.pcd -o batch --report batch.json --supervoxels batch_sv
mesh_capture      mesh $CAP -o capture_meshes --every 2 --report capture.json
mesh_bad          mesh $D/lidar/251370668.pcd -o bad.ply --voxel 0
mesh_missing      mesh missing.pcd -o missing.ply
stats_ply         stats a.ply
stats_off_json    stats b.off --json
render            render a.ply -o a.png --wireframe
synth_lidar       synth lidar --seed 1 -o scan.bin --labels scan_gt.txt
synth_lidar_pcd   synth lidar --seed 3 -o synth.pcd --labels synth_gt.txt --report synth.json
mesh_synth        mesh synth.pcd -o synth.ply --report synth_mesh.json --supervoxels synth_sv.txt
synth_bin         synth bin --part tee --seed 1 --parts 12 -o pile.ply --labels pile.txt --poses poses.json --template tee.ply --template-cloud tee_cloud.ply
synth_elbow       synth bin --part elbow --seed 2 --parts 8 -o elbows.ply --labels elbows.txt --poses elbow_poses.json
segment_57        segment $D/tabletop/test57.pcd -o t57.ply --labels t57.txt --voxel 0.0075 --seed 0.03 --report t57.json
segment_34        segment $D/tabletop/test34.pcd -o t34.ply --labels t34.txt --voxel 0.0075 --seed 0.03 --report t34.json
segment_16        segment $D/tabletop/test16.pcd -o t16.ply --labels t16.txt --report t16.json
segment_lccp      segment $D/tabletop/test57.pcd -o t57_lccp.ply --labels t57_lccp.txt --merge lccp --refine none
segment_pile      segment pile.ply -o pile_instances.ply --labels pile_seg.txt --voxel 2 --seed 8 --report pile_seg.json
eval_57           eval --gt $D/tabletop/test57.pcd --pred t57.txt --background-below 10 --json
eval_pile         eval --gt pile.txt --pred pile_seg.txt
register_lidar    register $D/lidar/251371071.pcd $D/lidar/251370668.pcd -o T.txt --report reg.json
register_icp      register $D/lidar/251371071.pcd $D/lidar/251370668.pcd -o T_icp.txt --icp-only --report reg_icp.json
register_chef     register $D/registration/chef.pcd $D/registration/rs1.pcd -o T_chef.txt --voxel 0.005 --normal-radius 0.01 --feature-radius 0.025 --max-distance 0.0125 --iterations 50000 --report reg_chef.json
localize_labels   localize pile.ply --labels pile.txt --template tee.ply -o poses_found.json
localize_segment  localize pile.ply --segment --segment-voxel 2 --segment-seed 8 --template tee.ply --voxel 2 --normal-radius 6 --feature-radius 12 --viewpoint 0,0,700 -o poses_segment.json
EOF
}

run_all() {  # BIN OUTDIR
  local bin=$1 out=$2 name args
  mkdir -p "$out/.cmd"
  while read -r name args; do
    [[ -z $name ]] && continue
    # shellcheck disable=SC2086  # ARGS are words on purpose
    (cd "$out" && "$bin" $args >".cmd/$name.out" 2>".cmd/$name.err" </dev/null; echo $? >".cmd/$name.rc") || true
  done < <(commands)
}

echo "running $(commands | grep -c .) commands with each build"
run_all "$ref_bin" "$work/out-ref"
run_all "$new_bin" "$work/out-new"

# ---------------------------------------------------------------- compare
# JSON: timing keys removed, then printed canonically; text: "12.3 ms" and
# "12.3 s" figures masked. Everything else byte for byte.
normalise() {  # FILE -> stdout
  case $1 in
    *.json)
      /usr/bin/python3 - "$1" <<'EOF'
import json, re, sys
timing = re.compile(r"(^|_)(ms|s|seconds|per_s|per_second|timing_ms|fps)$")
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not timing.search(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
try:
    with open(sys.argv[1]) as f:
        data = json.load(f)
except ValueError:
    sys.stdout.write(open(sys.argv[1], errors="replace").read())
    sys.exit(0)
json.dump(strip(data), sys.stdout, indent=1, sort_keys=True)
EOF
      ;;
    *.out | *.err) sed -E 's/[0-9]+(\.[0-9]+)?( ?)(ms|s|frames\/s)\b/<t>\2\3/g' "$1" ;;
    *) cat "$1" ;;
  esac
}

differ=0
while read -r rel; do
  a=$work/out-ref/$rel b=$work/out-new/$rel
  if [[ ! -e $a ]]; then echo "only in the new outputs: $rel"; differ=1; continue; fi
  if [[ ! -e $b ]]; then echo "only in the reference outputs: $rel"; differ=1; continue; fi
  if cmp -s "$a" "$b"; then continue; fi
  if ! cmp -s <(normalise "$a") <(normalise "$b"); then
    echo "differs: $rel"
    diff <(normalise "$a") <(normalise "$b") | head -8 | sed 's/^/    /' || true
    differ=1
  fi
done < <( (cd "$work/out-ref" && find . -type f; cd "$work/out-new" && find . -type f) | sed 's|^\./||' | sort -u)

files=$(cd "$work/out-new" && find . -type f | wc -l)
echo "$files files compared"
# Commands meant to fail (bad parameter, missing input) must fail, the
# others succeed: a check that compares two failures proves nothing.
for rc in "$work"/out-new/.cmd/*.rc; do
  name=$(basename "$rc" .rc)
  case $name in
    *_bad | *_missing) [[ $(cat "$rc") != 0 ]] || { echo "$name: exit 0, expected a failure"; differ=1; } ;;
    *) [[ $(cat "$rc") == 0 ]] || { echo "$name: exit $(cat "$rc"): $(head -1 "${rc%.rc}.err")"; differ=1; } ;;
  esac
done
if [[ $differ == 0 ]]; then
  echo "no differences against $ref"
else
  echo "differences against $ref (above)"
  exit 1
fi
