#!/usr/bin/env bash
# tests/fuzz/run.sh FUZZ_BUILD CLI SECONDS TIMEOUT [JOBS [TARGET,TARGET...]]
# Seeds (tests/fuzz/corpus/<target>/ plus make_seeds from a synth recording,
# the example config and the README) into FUZZ_BUILD/corpus/<target>/, then
# runs every FUZZ_BUILD/fuzz/*_fuzz for SECONDS with TIMEOUT s per input,
# JOBS targets at a time. Crash inputs go to FUZZ_BUILD/crashes/<target>/.
# Prints one line per target: runs, exec/s, cov, ft, corpus; exits non-zero
# when any target found a crash, a hang or a sanitizer report.
set -uo pipefail
fb=${1:?usage: run.sh FUZZ_BUILD CLI SECONDS TIMEOUT [JOBS]}
cli=${2:?} seconds=${3:-300} timeout=${4:-10} jobs=${5:-1} only=${6:-}
rec="$fb/seed-recording"
[ -f "$rec/recording.json" ] || "$cli" synth --scenario arm-across --seed 1 --size 160x120 --frames 3 -o "$rec" >/dev/null ||
  { echo "fuzz: cannot write the seed recording"; exit 1; }
"$fb/fuzz/make_seeds" "$fb/seeds" "$rec" config/boothscan.toml README.md || exit 1
export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Symbolised reports (file:line) need llvm-symbolizer, which clang-16 does not put on the PATH.
s=$(command -v llvm-symbolizer-16 || command -v llvm-symbolizer) && export ASAN_SYMBOLIZER_PATH=$s
run_one() {
  local bin=$1 name target
  name=$(basename "$bin"); target=${name%_fuzz}
  mkdir -p "$fb/corpus/$target" "$fb/crashes/$target"
  cp -n "$fb/seeds/$target"/* "$fb/corpus/$target/" 2>/dev/null
  [ -d "tests/fuzz/corpus/$target" ] && cp -n "tests/fuzz/corpus/$target"/* "$fb/corpus/$target/" 2>/dev/null
  "$bin" "$fb/corpus/$target" -max_total_time="$seconds" -timeout="$timeout" -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$fb/crashes/$target/" > "$fb/$target.log" 2>&1
  local rc=$?
  local last stats
  last=$(grep -E '^#[0-9]+' "$fb/$target.log" | tail -1)
  stats=$(grep -E 'stat::number_of_executed_units|stat::average_exec_per_sec' "$fb/$target.log" | awk '{print $2}' | paste -sd' ')
  printf 'fuzz: %-18s rc=%d runs/exec_per_s=%s  %s\n' "$target" "$rc" "${stats// //}" \
    "$(echo "$last" | grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9]+[a-zA-Z]*')"
  return $rc
}
fail=0 running=0
for bin in "$fb"/fuzz/*_fuzz; do
  t=$(basename "$bin"); t=${t%_fuzz}
  [ -n "$only" ] && [[ ",$only," != *",$t,"* ]] && continue
  run_one "$bin" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n || fail=1; running=$((running - 1)); fi
done
while [ "$running" -gt 0 ]; do wait -n || fail=1; running=$((running - 1)); done
[ $fail -eq 0 ] && echo "fuzz: no crash, hang or sanitizer report" || echo "fuzz: FAILED: see $fb/<target>.log and $fb/crashes/"
exit $fail
