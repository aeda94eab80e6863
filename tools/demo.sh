#!/usr/bin/env bash
# `make demo`: the whole emulated studio on one machine.
#
#   lucy build-rig -> lucy-bridge run --emulate (Flock of Birds on a pty, ADC strain gauges,
#   FreeD camera over UDP) in the background -> a UDP multicast group -> side by side, the
#   operator's session (lucy live: records the take, publishes its control state) and a
#   render node (lucy render-node: the program picture, fill and key, at the studio's frame
#   rate through the studio camera, to a video with alpha) -> lucy bake -> lucy render
#   --video (the baked take) -> a one-screen summary.
#
# The bridge is stopped whatever happens (an error, Ctrl-C), and everything temporary (the
# studio's pty links, logs, the take while it is written) lives in this run's own mktemp
# directory, so two runs never share a file. Outputs go to $OUT (default out/).
set -euo pipefail

VENV=${VENV:-.venv}
OUT=${OUT:-out}
LIVE_SECONDS=${LIVE_SECONDS:-20}   # how long Lucy performs live
NODE_ENGINE=${NODE_ENGINE:-workbench}  # the render node's engine (EEVEE: seconds a frame on a CPU)
NODE_RESOLUTION=${NODE_RESOLUTION:-480x270}
RESOLUTION=${RESOLUTION:-480x270}  # EEVEE on a CPU takes seconds per frame: keep it small
SAMPLES=${SAMPLES:-4}
VIDEO_FRAMES=${VIDEO_FRAMES:-1:120:4}  # 30 frames of the baked take, 4 s at 7.5 frames/s
PORT=${PORT:-47474}                # the bridge's output (bridge/studios/emulated.toml)
GROUP=${GROUP:-239.255.76.67}      # the studio's multicast group: operator and node both join
CONTROL_PORT=${CONTROL_PORT:-47476} # the operator's control channel, on the same group

started=$(date +%s)
work=$(mktemp -d "${TMPDIR:-/tmp}/lucy-demo.XXXXXX")
bridge_pid=""
step_pid=""

stop_bridge() {
  if [ -n "$bridge_pid" ] && kill -0 "$bridge_pid" 2>/dev/null; then
    kill -TERM "$bridge_pid" 2>/dev/null || true
    wait "$bridge_pid" 2>/dev/null || true
  fi
  bridge_pid=""
}
node_pid=""
cleanup() {
  if [ -n "$step_pid" ]; then kill -TERM "$step_pid" 2>/dev/null || true; fi
  if [ -n "$node_pid" ]; then kill -TERM "$node_pid" 2>/dev/null || true; fi
  stop_bridge
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM HUP

# Each step runs in the background and is waited for: `wait` returns at once on a signal,
# so Ctrl-C stops the demo even when the step itself (bpy) handles the interrupt.
run() {
  "$@" &
  step_pid=$!
  local status=0
  wait "$step_pid" || status=$?
  step_pid=""
  return "$status"
}

step() { printf '\n== %s\n' "$*"; }
fail() {
  echo "make demo: $1 failed; its log:" >&2
  tail -n 30 "$2" >&2
  exit 1
}

mkdir -p "$OUT"
# This run's own copy of the studio: the pty links in its temporary directory, the FreeD
# camera head on a free UDP port (a test or another studio may hold 40000).
freed_port=$("$VENV/bin/python" -c 'import socket
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
print(s.getsockname()[1])')
sed -e "s|/tmp/lucy-live/|$work/|g" -e "s|127.0.0.1:40000|127.0.0.1:$freed_port|" \
  -e "s|^port = 47474|port = $PORT|" -e "s|^address = \"127.0.0.1\"|address = \"$GROUP\"|" \
  bridge/studios/emulated.toml >"$work/studio.toml"

step "build Lucy"
run "$VENV/bin/lucy" build-rig --out "$OUT/lucy.blend"

# The emulated performer: sensors on its attention points (mount=points), as the
# calibration assumes without measured mounting offsets.
PERFORMER=${PERFORMER:-height=1.70&seed=1&mount=points}

step "calibrate: the performer holds the calibration poses in the emulated studio"
rm -f "$work/calibration.take"
run "$VENV/bin/lucy-bridge" record --config "$work/studio.toml" --emulate \
  --emulate-motion "sim://calibration?$PERFORMER" \
  --out "$work/calibration.take" --seconds 30.5 --quiet-network >"$work/calibration.log" 2>&1 ||
  fail "recording the calibration" "$work/calibration.log"
run "$VENV/bin/lucy" calibrate "$work/calibration.take" --out "$OUT/performer.json" \
  >"$work/calibrate.log" 2>&1 ||
  fail "lucy calibrate" "$work/calibrate.log"

step "the emulated studio streams to udp://$GROUP:$PORT"
"$VENV/bin/lucy-bridge" run --config "$work/studio.toml" --emulate \
  --emulate-motion "sim://calisthenics?$PERFORMER&speed=1" \
  --seconds $((LIVE_SECONDS + 120)) >"$work/bridge.log" 2>&1 &
bridge_pid=$!

step "Lucy performs live for $LIVE_SECONDS s: the operator's session records, a render node puts the program out"
# Both join the group; the node renders what the operator's control channel says (tables,
# profile, delays, lens, method). Both start together and listen for the same time.
"$VENV/bin/lucy" render-node --source "udp://$GROUP:$PORT" --rig "$OUT/lucy.blend" \
  --profile "$OUT/performer.json" --control "udp://$GROUP:$CONTROL_PORT" \
  --engine "$NODE_ENGINE" --resolution "$NODE_RESOLUTION" --video "$work/program.mov" \
  --seconds "$LIVE_SECONDS" --summary "$work/node.json" --name program \
  >"$work/node.log" 2>&1 &
node_pid=$!
run "$VENV/bin/lucy" live --source "udp://$GROUP:$PORT" --rig "$OUT/lucy.blend" \
  --profile "$OUT/performer.json" --record "$work/live.take" \
  --control "udp://$GROUP:$CONTROL_PORT" --seconds "$LIVE_SECONDS" \
  --summary "$work/live.json" >"$work/live.log" 2>&1 || fail "lucy live" "$work/live.log"
grep '^INFO: live:' "$work/live.log" || true
node_status=0
wait "$node_pid" || node_status=$?
[ "$node_status" -eq 0 ] || fail "lucy render-node" "$work/node.log"
grep 'frames due' "$work/node.log" || true
stop_bridge

# The run's results into $OUT, replacing the last run's.
rm -f "$OUT/live.take" "$OUT/program.mov"
mv "$work/live.take" "$OUT/live.take"
mv "$work/program.mov" "$OUT/program.mov"
cp "$work/live.json" "$OUT/live.json"
cp "$work/node.json" "$OUT/node.json"
cp "$work/bridge.log" "$OUT/bridge.log"

step "bake the live take"
# From frame 1, where the video below starts (a take with timecode keys at its timecode
# frames by default: 09:00:00:00 at 25 fps is frame 810000).
run "$VENV/bin/lucy" bake "$OUT/live.take" --rig "$OUT/lucy.blend" --out "$OUT/demo.blend" \
  --start-frame 1

step "render the baked take to a video ($VIDEO_FRAMES, $RESOLUTION)"
run "$VENV/bin/lucy" render "$OUT/demo.blend" --video "$OUT/demo.mp4" --frames "$VIDEO_FRAMES" \
  --resolution "$RESOLUTION" --samples "$SAMPLES" >"$work/render.log" 2>&1 ||
  fail "lucy render" "$work/render.log"

"$VENV/bin/python" tools/demo_summary.py --out "$OUT" --port "$PORT" --group "$GROUP" \
  --resolution "$RESOLUTION" --seconds $(($(date +%s) - started))
