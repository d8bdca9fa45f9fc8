#!/usr/bin/env bash
# Runs each GoogleTest binary given, then prints one closing line over all of
# them: "tests: N passed, N failed, N skipped". Exits non-zero if any failed.
# BOOTHSCAN_EXEC_WRAPPER, when set, is put before each binary (split on spaces), e.g.
# "qemu-aarch64-static" to run arm64 binaries.
# BOOTHSCAN_SUITE_TIMEOUT_S, when set, kills a binary (SIGKILL: a program
# under qemu-user may not act on SIGTERM) that runs longer, as a failure.
set -uo pipefail
passed=0 failed=0 skipped=0 broken=0
for bin in "$@"; do
  [ -x "$bin" ] || { echo "run_suites: $bin: not built" >&2; broken=1; continue; }
  echo "== $bin"
  log=$(mktemp)
  # shellcheck disable=SC2086  # the wrapper is a command line
  limit=()
  [ -n "${BOOTHSCAN_SUITE_TIMEOUT_S:-}" ] && limit=(timeout -s KILL "$BOOTHSCAN_SUITE_TIMEOUT_S")
  "${limit[@]}" ${BOOTHSCAN_EXEC_WRAPPER:-} "$bin" --gtest_color=no 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
  f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*, listed below:/\1/p' "$log" | tail -1)
  s=$(sed -n 's/^\[  SKIPPED \] \([0-9]*\) test.*, listed below:/\1/p' "$log" | tail -1)
  passed=$((passed + ${p:-0})); failed=$((failed + ${f:-0})); skipped=$((skipped + ${s:-0}))
  # A crash or an abort leaves no summary: count the binary as a failure.
  if [ "$rc" -eq 137 ] && [ -n "${BOOTHSCAN_SUITE_TIMEOUT_S:-}" ]; then
    echo "run_suites: $bin killed after ${BOOTHSCAN_SUITE_TIMEOUT_S} s" >&2
  fi
  if [ "$rc" -ne 0 ] && [ -z "$f" ]; then failed=$((failed + 1)); echo "run_suites: $bin exited $rc" >&2; fi
  rm -f "$log"
done
echo
echo "tests: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ] && [ "$broken" -eq 0 ]
