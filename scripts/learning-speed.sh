#!/usr/bin/env bash
# How fast each distance optimiser fills a useful database (issue 17): pretraining with
# neighbour_spsa refining by SPSA (the paper) and by Broyden's method (learner.optimiser), in
# steps of STEP episodes; after each step the held-out evaluation (eval, 200 targets). Prints
# the episodes and pretraining seconds each needed to reach 90 % held-out exact hits (eval's
# hit_rate: the key's own cell answers; with neighbours every method is near 100 % at once), and
# the curve.
#   scripts/learning-speed.sh [STEP] [MAX]      (defaults 250 and 5000; build/bin/calfree)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CALFREE_BIN:-build/bin/calfree}
step=${1:-250}
max=${2:-5000}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for opt in spsa broyden; do
  db="$work/$opt.db"
  episodes=0
  seconds=0
  reached=""
  echo "optimiser $opt:"
  while [ "$episodes" -lt "$max" ]; do
    p=$("$bin" pretrain --db "$db" -n "$step" --no-report --json --set learner.optimiser="$opt" 2>/dev/null)
    e=$("$bin" eval --db "$db" -n 200 --json 2>/dev/null)
    episodes=$((episodes + step))
    read -r seconds share moves <<<"$(python3 -c '
import json, sys
p, e, s = json.loads(sys.argv[1]), json.loads(sys.argv[2]), float(sys.argv[3])
print("%.2f %.3f %.1f" % (s + p["wall_s"], e["hit_rate"], p["mean_moves"]["cold"] or 0))
' "$p" "$e" "$seconds")"
    echo "  $episodes episodes, ${seconds} s: held-out exact hits $share (cold episodes: $moves moves)"
    if [ -z "$reached" ] && python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) >= 0.9 else 1)" "$share"; then
      reached="$episodes episodes, $seconds s of pretraining"
      break
    fi
  done
  echo "  90 % reached after: ${reached:-not within $max episodes}"
done
