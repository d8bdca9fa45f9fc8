#!/usr/bin/env bash
# tests/soak/soak.sh BUILD [CAPTURES] [LEAK_DAEMON [LEAK_CAPTURES]]
#
# The real boothscand on the demo recording (the arm-across synth scenario),
# CAPTURES captures one after the other (default 2000). Every 100 it prints
# RSS, open fds (see fds() below), threads and the mean time per capture of those 100; at the
# end it checks RSS after the last within 2 % of RSS after 100, and fd and
# thread counts constant. Then, when LEAK_DAEMON (a boothscand linked with
# LeakSanitizer: -fsanitize=leak, or an ASan build's) exists, LEAK_CAPTURES
# captures (default 50) with it, and LeakSanitizer must report nothing at
# exit. Exit 0 when every check holds.
set -uo pipefail
build=${1:?usage: soak.sh BUILD [CAPTURES] [LEAK_DAEMON [LEAK_CAPTURES]]}
captures=${2:-2000}
leak_daemon=${3:-}
leak_captures=${4:-50}
cli="$build/bin/boothscan"
work=$(mktemp -d "${TMPDIR:-/tmp}/boothscan-soak-XXXXXX")
pid=
cleanup() { [ -n "$pid" ] && kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT

recording="$build/demo-recording"
[ -f "$recording/recording.json" ] || "$cli" synth --scenario arm-across --seed 1 -o "$recording" >/dev/null ||
  { echo "soak: cannot write the demo recording"; exit 1; }

# start_daemon BINARY STATE_DIR: starts it, waits for ready; sets $pid and $sock.
start_daemon() {
  local bin=$1 state=$2
  mkdir -p "$state"
  install -m 0600 config/boothscan.toml "$state/boothscan.toml"
  sock="$state/control.sock"
  "$bin" --config "$state/boothscan.toml" \
    --set "replay.recording=\"$(realpath "$recording")\"" \
    --set "storage.scans_dir=\"$state/scans\"" --set "storage.state_dir=\"$state\"" \
    --set "control.socket=\"$sock\"" --set 'control.group=""' \
    --set storage.keep_last=5 --set storage.min_free_mb=0 2>"$state/boothscand.log" &
  pid=$!
  for _ in $(seq 300); do
    "$cli" status --socket "$sock" 2>/dev/null | grep -q ready && return 0
    kill -0 "$pid" 2>/dev/null || { echo "soak: boothscand exited:"; cat "$state/boothscand.log"; return 1; }
    sleep 0.1
  done
  echo "soak: boothscand not ready in 30 s"; return 1
}

capture() {
  # not_ready right after a scan (the ring refills): retry, as an operator would.
  for _ in $(seq 200); do
    local out rc
    out=$("$cli" capture --wait --socket "$sock" 2>&1); rc=$?
    [ $rc -eq 0 ] && return 0
    case "$out" in *not_ready*|*"not ready"*) sleep 0.05 ;; *) echo "soak: capture failed ($rc): $out"; return 1 ;; esac
  done
  echo "soak: capture never ready"; return 1
}

rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$pid/status"; }
threads() { awk '/^Threads:/ {print $2}' "/proc/$pid/status"; }
# Open fds, leaving out the ones that are open only for a moment by design:
# the replay camera decoding one frame's PNG from the recording (it streams
# frames all the time, and under load a decode can outlast every sample) and
# the worker's files inside a scan's .partial directory. A leak of either kind
# shows as more than two of them at once, which fails the soak.
fds() {
  local min=100000 n t transient
  for _ in $(seq 10); do
    n=0 transient=0
    for f in /proc/"$pid"/fd/*; do
      t=$(readlink "$f" 2>/dev/null) || continue
      case "$t" in "$recording_real"/*|*.partial|*.partial/*) transient=$((transient + 1)) ;; *) n=$((n + 1)) ;; esac
    done
    [ "$transient" -gt "$max_transient" ] && max_transient=$transient
    [ "$n" -lt "$min" ] && min=$n
    sleep 0.05
  done
  echo "$min"
}
recording_real=$(realpath "$recording")
max_transient=0

fail=0
start_daemon "$build/bin/boothscand" "$work/soak" || exit 1
printf '%8s %10s %5s %8s %14s\n' captures rss_kb fds threads ms_per_capture
rss100= fds100= thr100= rss_last=
t0=$(date +%s%N)
for i in $(seq "$captures"); do
  capture || { fail=1; break; }
  if [ $((i % 100)) -eq 0 ]; then
    t1=$(date +%s%N)
    r=$(rss_kb) t=$(threads)
    fds > "$work/fds"; f=$(cat "$work/fds")
    printf '%8d %10d %5d %8d %14.1f\n' "$i" "$r" "$f" "$t" "$(echo "($t1 - $t0) / 100 / 1000000" | bc -l)"
    t0=$t1
    if [ "$i" -eq 100 ]; then rss100=$r fds100=$f thr100=$t; fi
    [ -n "$fds100" ] && [ "$f" -ne "$fds100" ] && { echo "soak: open fds changed: $fds100 after 100, $f after $i"; fail=1; }
    [ -n "$thr100" ] && [ "$t" -ne "$thr100" ] && { echo "soak: threads changed: $thr100 after 100, $t after $i"; fail=1; }
    rss_last=$r
  fi
done
echo "soak: at most $max_transient recording or .partial files open at a sample"
if [ "$max_transient" -gt 2 ]; then echo "soak: $max_transient recording or .partial files open at once (at most 2 expected)"; fail=1; fi
if [ -n "$rss100" ] && [ -n "$rss_last" ]; then
  growth=$(echo "($rss_last - $rss100) * 100 / $rss100" | bc -l)
  printf 'soak: RSS %d kB after 100, %d kB after %d captures (%+.2f %%)\n' "$rss100" "$rss_last" "$captures" "$growth"
  if [ "$(echo "$growth > 2 || $growth < -2" | bc -l)" -eq 1 ]; then echo "soak: RSS moved more than 2 %"; fail=1; fi
fi
kill -TERM "$pid"; wait "$pid"; rc=$?; pid=
[ $rc -eq 0 ] || { echo "soak: boothscand exited $rc after SIGTERM"; tail -5 "$work/soak/boothscand.log"; fail=1; }

if [ -n "$leak_daemon" ] && [ -x "$leak_daemon" ]; then
  echo "soak: $leak_captures captures under LeakSanitizer ($leak_daemon)"
  export ASAN_OPTIONS=detect_leaks=1:exitcode=23 LSAN_OPTIONS=exitcode=23 UBSAN_OPTIONS=print_stacktrace=1
  start_daemon "$leak_daemon" "$work/leak" || exit 1
  t0=$(date +%s%N)
  for i in $(seq "$leak_captures"); do capture || { fail=1; break; }; done
  t1=$(date +%s%N)
  kill -TERM "$pid"; wait "$pid"; rc=$?; pid=
  if grep -q "LeakSanitizer\|AddressSanitizer\|runtime error" "$work/leak/boothscand.log" || [ $rc -ne 0 ]; then
    echo "soak: sanitizer report or exit $rc:"; grep -A30 "Sanitizer\|runtime error" "$work/leak/boothscand.log" | head -80
    fail=1
  else
    printf 'soak: LeakSanitizer: no leak over %d captures (exit %d, %.1f ms per capture)\n' "$leak_captures" "$rc" \
      "$(echo "($t1 - $t0) / $leak_captures / 1000000" | bc -l)"
  fi
elif [ -n "$leak_daemon" ]; then
  echo "soak: SKIP leak check: $leak_daemon not built"
fi
[ $fail -eq 0 ] && echo "soak: PASS" || echo "soak: FAIL"
exit $fail
