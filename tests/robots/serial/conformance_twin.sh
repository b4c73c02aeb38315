#!/usr/bin/env bash
# The serial driver held to the robot contract (calfree conformance, issue 19) over a real
# pseudo-terminal: `calfree twin` serves the simulated PA-10 as the serial device (no cameras),
# and configs/hardware.yaml, unchanged but for the port, runs `calfree conformance serial`.
# Every wait is bounded; the twin is stopped however the checks end.
set -euo pipefail
bin=$1
configs=$2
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
"$bin" twin --config "$work/twin.yaml" --serial-link "$work/arm" --no-http --json \
  > "$work/twin.out" 2> "$work/twin.err" &
twin=$!
# up once it has printed its JSON (the link is there by then)
for _ in $(seq 600); do
  [ -s "$work/twin.out" ] && break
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
"$bin" conformance serial --config "$configs/hardware.yaml" --set "robot.port=$work/arm"
