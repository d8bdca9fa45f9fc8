#!/bin/bash
# tools/texture_seeds.sh — the texture recovery's figures over several synth
# seeds: arm-across, both-arms and side-step, each with and without sway,
# rendered by `boothscan synth` and measured by `boothscan reconstruct
# --evaluate`. One seed is one sample of the sensor noise; a change to the
# tracker that moves seed 1's row by a few pixels is measured here before it
# is believed.
#
# usage: tools/texture_seeds.sh [-n SEEDS] [-j JOBS] [-d DIR]
#   -n SEEDS  seeds 1..SEEDS (default 6)
#   -j JOBS   reconstructions run at once (default 2)
#   -d DIR    where the recordings are kept between runs (default build/texture-seeds)
# The boothscan binary is $BOOTHSCAN (default build/bin/boothscan).
# Prints one row per recording, then per case the means and how many onsets
# lie within +-1 frame of the truth. Exit status: 0, or 1 when a command failed
# (its output is kept in DIR/NAME.log).
set -euo pipefail

seeds=6 jobs=2 dir=build/texture-seeds
while getopts "n:j:d:h" opt; do
  case $opt in
    n) seeds=$OPTARG ;;
    j) jobs=$OPTARG ;;
    d) dir=$OPTARG ;;
    *) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 2 ;;
  esac
done
bin=${BOOTHSCAN:-build/bin/boothscan}
[ -x "$bin" ] || { echo "texture_seeds: $bin not built (make $bin)" >&2; exit 1; }
mkdir -p "$dir"

names=()
for seed in $(seq 1 "$seeds"); do
  for scenario in arm-across both-arms side-step; do
    for sway in 0 1; do names+=("${scenario}_${sway}_${seed}"); done
  done
done

run_one() {
  local name=$1 scenario=${1%_*_*} rest=${1#*_} sway seed
  sway=${rest%_*} seed=${rest#*_}
  local rec="$dir/$name" log="$dir/$name.log"
  if [ ! -f "$rec/recording.json" ]; then
    "$bin" synth --scenario "$scenario" $([ "$sway" = 1 ] && echo --sway) --seed "$seed" -o "$rec" > "$log" 2>&1 ||
      { echo "$name FAILED synth"; return; }
  fi
  local out
  out=$(mktemp -d)
  if ! "$bin" reconstruct "$rec" -o "$out/scan" --evaluate "$rec/truth" > "$log" 2>&1; then
    rm -rf "$out"
    echo "$name FAILED reconstruct"
    return
  fi
  rm -rf "$out"
  awk -v name="$name" '
    /recovered colour error/ { err = $NF }
    /recovered texels occluder-like/ { occ = $NF }
    /onset found\/truth per occluder/ { sub(/.*per occluder */, ""); onsets = $0 }
    END { printf "%s %s %s %s\n", name, err, occ, onsets }' "$log"
}

results=$(mktemp)
trap 'rm -f "$results"' EXIT
for name in "${names[@]}"; do
  run_one "$name" >> "$results" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 0.2; done
done
wait

sort -o "$results" "$results"
status=0
grep -q FAILED "$results" && status=1
printf '%-18s %9s %9s  %s\n' recording "error/255" "occ-like%" "onset found/truth per occluder"
awk '{ printf "%-18s %9s %9s  %s\n", $1, $2, $3, substr($0, index($0, $4)) }' "$results"
echo
awk '
  $2 == "FAILED" { next }
  {
    split($1, p, "_"); key = p[1] (p[2] == 1 ? ", sway" : "")
    n[key]++; err[key] += $2; occ[key] += $3; if ($3 >= 2) over[key]++
    for (i = 4; i <= NF; i++) {
      split($i, o, "/"); total[key]++
      if (o[1] != "-" && (o[1] - o[2] <= 1 && o[2] - o[1] <= 1)) ok[key]++
    }
  }
  END {
    printf "%-18s %6s %9s %12s %14s\n", "case", "n", "error/255", "occ-like %", "onsets +-1"
    for (k in n) {
      printf "%-18s %6d %9.2f %12.2f %10d/%d  (occ-like >= 2 %%: %d)\n", k, n[k], err[k] / n[k], occ[k] / n[k],
             ok[k], total[k], over[k]
      N += n[k]; E += err[k]; O += occ[k]; K += ok[k]; T += total[k]
    }
    if (N) printf "%-18s %6d %9.2f %12.2f %10d/%d\n", "all", N, E / N, O / N, K, T
  }' "$results" | { read -r header; echo "$header"; sort; }
exit $status
