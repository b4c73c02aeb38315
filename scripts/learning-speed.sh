#!/usr/bin/env bash
# How many pretraining episodes, and how many seconds of pretraining, until database_only hits
# exactly at least 90 % of 200 held-out targets: with and without learner.learn_visited, and with
# the distance optimiser SPSA (the paper) or Broyden's method (learner.optimiser, issue 17).
# Pretrains in growing steps into one database file (each step continues the episode numbering,
# so the file after N episodes is the one an N-episode run makes) and evaluates after each.
#
#   bash scripts/learning-speed.sh [BUILD_DIR] [CONFIG]     (defaults: build, the embedded one)
#
# Prints one markdown table; needs the program built (README command one or two).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
config=${2:-}
bin="$build/bin/calfree"
[ -x "$bin" ] || { echo "learning-speed: $bin not built (run README command one first)" >&2; exit 2; }
cfg=()
[ -n "$config" ] && cfg=(--config "$config")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
steps=(250 250 500 1000 2000 4000 8000 16000 32000)

num() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }

echo "| optimiser | learn_visited | episodes | pretraining s | held-out exact hits | hits + neighbours |"
echo "|---|---|---|---|---|---|"
for run in spsa:true broyden:true spsa:false broyden:false; do
  optimiser=${run%%:*}
  visited=${run##*:}
  db="$work/db-$optimiser-$visited.db"
  episodes=0
  seconds=0
  for n in "${steps[@]}"; do
    "$bin" pretrain "${cfg[@]}" --set learner.learn_visited=$visited \
      --set learner.optimiser="$optimiser" --db "$db" -n "$n" \
      --no-report --json > "$work/p.json" 2> "$work/err" || { cat "$work/err" >&2; exit 1; }
    episodes=$((episodes + n))
    seconds=$(python3 -c "print(round($seconds + $(num "$work/p.json" wall_s), 1))")
    "$bin" eval "${cfg[@]}" --db "$db" --json > "$work/e.json" 2> "$work/err" ||
      { cat "$work/err" >&2; exit 1; }
    hit=$(num "$work/e.json" hit_rate)
    nbr=$(num "$work/e.json" neighbour_rate)
    printf "| %s | %s | %d | %s | %.1f %% | %.1f %% |\n" "$optimiser" "$visited" "$episodes" "$seconds" \
      "$(python3 -c "print($hit * 100)")" "$(python3 -c "print(($hit + $nbr) * 100)")"
    python3 -c "import sys; sys.exit(0 if $hit >= 0.9 else 1)" && break
  done
done
echo
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
