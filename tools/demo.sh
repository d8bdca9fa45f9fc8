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
