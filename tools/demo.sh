#!/usr/bin/env bash
# make demo: the main job on the bundled default.
#   1. boothscan synth writes the bundled recording (arm-across, seed 1) to
#      build/demo-recording/ (with ground truth in truth/).
#   2. boothscan reconstruct models it into build/demo-scan/ and prints the
#      quality table against the ground truth.
set -euo pipefail
build=${1:-build}
bin="$build/bin/boothscan"
recording="$build/demo-recording"
scan="$build/demo-scan"

echo "demo: boothscan synth --scenario arm-across --seed 1 -o $recording"
"$bin" synth --scenario arm-across --seed 1 -o "$recording"
if "$bin" reconstruct --help >/dev/null 2>&1; then
  echo "demo: boothscan reconstruct $recording -o $scan --evaluate $recording/truth"
  "$bin" reconstruct "$recording" -o "$scan" --evaluate "$recording/truth"
  echo "demo: model written to $scan/model.obj (open it in Blender or MeshLab)"
else
  echo "demo: recording written to $recording"
fi

# 3. The booth itself: boothscand on config/boothscan.toml (replay of the
#    recording above), state and socket under $build/demo-state, no root.
daemon="$build/bin/boothscand"
if [ -x "$daemon" ]; then
  state="$build/demo-state"
  rm -rf "$state"
  mkdir -p "$state"
  config="$state/boothscan.toml"
  # The daemon refuses a config file group or others may write.
  install -m 0600 config/boothscan.toml "$config"
  set_args=(--set "replay.recording=\"$(realpath "$recording")\""
            --set "storage.scans_dir=\"$(realpath "$state")/scans\""
            --set "storage.state_dir=\"$(realpath "$state")\""
            --set "control.socket=\"$(realpath "$state")/control.sock\""
            --set 'control.group=""')
  echo "demo: boothscand --config $config ${set_args[*]}"
  "$daemon" --config "$config" "${set_args[@]}" 2>"$state/boothscand.log" &
  pid=$!
  trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null' EXIT
  for _ in $(seq 100); do
    [ -S "$state/control.sock" ] && break
    kill -0 $pid 2>/dev/null || { echo "demo: boothscand exited:"; cat "$state/boothscand.log"; exit 1; }
    sleep 0.1
  done
  sleep 1  # let the ring fill with a second of frames
  echo "demo: boothscan capture --wait"
  "$bin" capture --wait --socket "$state/control.sock" || {
    echo "demo: capture failed; daemon log:"; cat "$state/boothscand.log"; exit 1; }
  scan=$(readlink -f "$state/scans/latest")
  echo "demo: scan written to $scan"
  if [ -f "$scan/preview.png" ]; then
    echo "demo: preview at $scan/preview.png"
  else
    echo "demo: no preview.png in the scan (the scan writer did not write one)"
  fi
  # scan.json is pretty-printed: the timings are the lines of its "timings_ms" object.
  echo "demo: timings (ms): $(sed -n '/"timings_ms"/,/}/p' "$scan/scan.json" | sed '1d;$d' | tr -d ' \n')"
  kill -TERM $pid
  wait $pid && echo "demo: boothscand stopped (exit 0)"
  trap - EXIT
  echo "demo: daemon log in $state/boothscand.log"
fi
