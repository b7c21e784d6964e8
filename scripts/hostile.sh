#!/usr/bin/env bash
# Hostile geometry through every command: prints one row per input with the
# exit code of each command (0 ok, 1 usage, 2 input, 3 algorithm; >128 or
# "SAN" = crash / sanitizer report) and "NaN" when an output holds NaN/inf.
# usage: hostile.sh SVKIT_BINARY INPUT_DIR WORK_DIR
set -u
B=$1; IN=$2; W=$3
mkdir -p "$W"
printf '%-12s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s\n' input info convert filter normals mesh stats render \
  segment eval register localize
for f in p0 p1 p2 p3 identical collinear coplanar_h coplanar_v grid offset_1e6 scale_1e-6; do
  s=1; sensor=0,0,0
  [[ $f == scale_1e-6 ]] && s=0.000001
  [[ $f == offset_1e6 ]] && sensor=1000000,2000000,100
  sc() { /usr/bin/python3 -c "print(repr($1*$s))"; }
  i=$IN/$f.pcd; o=$W/$f; rm -rf "$o"; mkdir -p "$o"
  res=()
  run() {  # name, then the command
    local name=$1; shift
    "$@" >"$o/$name.out" 2>"$o/$name.err"; local rc=$?
    grep -q -E 'Sanitizer|runtime error' "$o/$name.err" && rc=SAN
    echo "$rc"
  }
  nanq() { [[ -f $1 ]] && grep -a -q -i -E '(^|[ ,])-?(nan|inf)' "$1" && echo "+NaN"; }
  r=$(run info "$B" info "$i" --json); res+=("$r")
  r=$(run convert "$B" convert "$i" "$o/c.ply" --encoding ascii -q); res+=("$r$(nanq "$o/c.ply")")
  r=$(run filter "$B" filter "$i" -o "$o/f.pcd" --encoding ascii --remove-plane "$(sc 0.2)" --sor 8,1 \
      --radius-outliers "$(sc 0.5)",2 --voxel "$(sc 0.2)" -q); res+=("$r$(nanq "$o/f.pcd")")
  r=$(run normals "$B" normals "$i" -o "$o/n.pcd" --encoding ascii -k 8 --viewpoint "$sensor" -q); res+=("$r$(nanq "$o/n.pcd")")
  r=$(run mesh "$B" mesh "$i" -o "$o/m.ply" --encoding ascii --voxel "$(sc 0.2)" --seed "$(sc 1)" --max-edge "$(sc 2)" \
      --min-range "$(sc 0.1)" --sensor "$sensor" --report "$o/m.json" -q); res+=("$r$(nanq "$o/m.ply")$(nanq "$o/m.json")")
  if [[ -f $o/m.ply ]]; then
    r=$(run stats "$B" stats "$o/m.ply" --json); res+=("$r$(nanq "$o/stats.out")")
    r=$(run render "$B" render "$o/m.ply" -o "$o/r.png" --width 160 --height 100 -q); res+=("$r")
  else
    res+=("-" "-")
  fi
  # segment (voxel 0.2, seed 0.8 in the input's scale), eval of its labels against
  # all-ones labels, register of the cloud onto itself, localize of the cloud as
  # one instance against itself as the template.
  awk 'f { print 1 } /^DATA/ { f = 1 }' "$i" >"$o/ones.txt"
  r=$(run segment "$B" segment "$i" -o "$o/s.ply" --labels "$o/s.txt" --voxel "$(sc 0.2)" --seed "$(sc 0.8)" \
      --report "$o/s.json" -q); res+=("$r$(nanq "$o/s.ply")$(nanq "$o/s.json")")
  if [[ -f $o/s.txt ]]; then
    r=$(run eval "$B" eval --gt "$o/ones.txt" --pred "$o/s.txt" --json); res+=("$r$(nanq "$o/eval.out")")
  else
    res+=("-")
  fi
  r=$(run register "$B" register "$i" "$i" -o "$o/T.txt" --voxel "$(sc 0.5)" --report "$o/T.json" -q)
  res+=("$r$(nanq "$o/T.txt")$(nanq "$o/T.json")")
  r=$(run localize "$B" localize "$i" --labels "$o/ones.txt" --template "$i" -o "$o/poses.json" --voxel "$(sc 0.5)" -q)
  res+=("$r$(nanq "$o/poses.json")")
  printf '%-12s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s %-8s\n' "$f" "${res[@]}"
done
