#!/usr/bin/env bash
# A plugin of the hardware path held to its contract (calfree conformance, issue 19) over
# `calfree twin`, which serves the simulated PA-10 as the hardware would be:
#   conformance_twin.sh CALFREE CONFIGS serial    the serial driver, over a real pseudo-terminal
#   conformance_twin.sh CALFREE CONFIGS captured  the captured cameras, over the twin's MJPEG
#                                                 streams (an HTTP port the twin picks)
# configs/hardware.yaml runs unchanged but for the port and the stream addresses. Every wait is
# bounded; the twin is stopped however the checks end.
set -euo pipefail
bin=$1
configs=$2
plugin=$3
case "$plugin" in
  serial) http=(--no-http) ;;
  captured) http=(--http 127.0.0.1:0) ;;
  *) echo "conformance_twin.sh: plugin must be serial or captured, not '$plugin'" >&2; exit 2 ;;
esac
work=$(mktemp -d)
twin=
cleanup() {
  if [ -n "$twin" ]; then
    kill "$twin" 2> /dev/null || true
    wait "$twin" 2> /dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT
cat > "$work/twin.yaml" <<YAML
include: $configs/sim.yaml
robot: {plugin: bullet_pa10, dynamics: kinematic}
YAML
"$bin" twin --config "$work/twin.yaml" --serial-link "$work/arm" "${http[@]}" --json \
  > "$work/twin.out" 2> "$work/twin.err" &
twin=$!
# up once it has printed its JSON (the link and the streams are there by then)
for _ in $(seq 600); do
  [ -s "$work/twin.out" ] && python3 -c 'import json,sys; json.load(open(sys.argv[1]))' \
    "$work/twin.out" 2> /dev/null && break
  if ! kill -0 "$twin" 2> /dev/null; then
    echo "twin exited early:" >&2
    cat "$work/twin.err" >&2
    exit 1
  fi
  sleep 0.1
done
if ! [ -s "$work/twin.out" ]; then
  echo "twin did not come up in 60 s:" >&2
  cat "$work/twin.err" >&2
  exit 1
fi
sets=(--set "robot.port=$work/arm")
if [ "$plugin" = captured ]; then
  sources=$(python3 -c 'import json,sys; print("[" + ", ".join(json.load(open(sys.argv[1]))["cameras"]) + "]")' \
    "$work/twin.out")
  sets+=(--set "vision.sources=$sources")
fi
"$bin" conformance "$plugin" --config "$configs/hardware.yaml" "${sets[@]}"
