#!/usr/bin/env bash
# The figures of the database answers (issue 13), on the default config: pretrain 20000
# episodes, then on 200 held-out targets with the rendered cameras the first database move and
# the final result after at most eval.max_moves moves, for the default answers (affine) and for
# the paper's cell means (database.answer=mean, the same database); pretraining moves per
# pattern; `calfree reach` at the default target in simulation and over `calfree twin`; tracking
# the 100 mm/s ball.
#
#   bash scripts/answers.sh [BUILD_DIR] [EPISODES]     (defaults: build, 20000)
#
# Prints one markdown table; needs the program built (README command one or two). About 3
# minutes on 2 idle cores.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
episodes=${2:-20000}
bin="$build/bin/calfree"
[ -x "$bin" ] || { echo "answers: $bin not built (run README command one first)" >&2; exit 2; }
work=$(mktemp -d)
twin_pid=
cleanup() {
  [ -n "$twin_pid" ] && kill "$twin_pid" 2> /dev/null && wait "$twin_pid" 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT
db="$work/calfree.db"
run() { # run NAME ARGS...: the command's JSON into $work/NAME.json
  local name=$1
  shift
  "$@" --json > "$work/$name.json" 2> "$work/$name.err" || { cat "$work/$name.err" >&2; exit 1; }
}
get() { # get NAME KEY[.KEY...] [FORMAT]
  python3 - "$work/$1.json" "$2" "${3:-{:.1f\}}" << 'EOF'
import json, sys
v = json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."):
    v = v[k]
print("null" if v is None else sys.argv[3].format(v))
EOF
}
pct() { get "$1" "$2" "{:.1%}"; }

run pretrain "$bin" pretrain --db "$db" -n "$episodes" --no-report
run affine "$bin" eval --db "$db"
run mean "$bin" eval --db "$db" --set database.answer=mean
cp "$db" "$work/reach.db"
run reach "$bin" reach --db "$work/reach.db" --target 700,0,600
run track "$bin" track --db "$db" --no-report

# the same reach over the hardware path: the twin stands in for the arm and its cameras
cp "$db" "$work/twin.db"
"$bin" twin --serial-link "$work/arm" --http 127.0.0.1:0 --target 700,0,600 --json \
  > "$work/twin.out" 2> "$work/twin.err" &
twin_pid=$!
for _ in $(seq 200); do [ -s "$work/twin.out" ] && break; sleep 0.1; done
sources=$(python3 -c "import json,sys; print(','.join(json.load(open(sys.argv[1]))['cameras']))" \
  "$work/twin.out")
run twin_reach "$bin" reach --config configs/hardware.yaml --set "robot.port=$work/arm" \
  --set "vision.sources=[$sources]" --db "$work/twin.db"

echo "| figure ($episodes episodes, 200 held-out targets, rendered cameras) | affine (default) | mean (paper) |"
echo "|---|---|---|"
echo "| first move: success (J < end condition) | $(pct affine first_move.success_rate) | $(pct mean first_move.success_rate) |"
echo "| first move: mean J | $(get affine first_move.mean_J) px | $(get mean first_move.mean_J) px |"
echo "| first move: tip error mean / p95 | $(get affine first_move.mean_tip_error_mm) / $(get affine first_move.p95_tip_error_mm) mm | $(get mean first_move.mean_tip_error_mm) / $(get mean first_move.p95_tip_error_mm) mm |"
echo "| first move: clamped or refused | $(pct affine first_move.clamped_rate) | $(pct mean first_move.clamped_rate) |"
echo "| final: success, mean moves | $(pct affine final.success_rate) in $(get affine final.mean_moves {:.2f}) | $(pct mean final.success_rate) in $(get mean final.mean_moves {:.2f}) |"
echo "| final: tip error mean / p95 | $(get affine final.mean_tip_error_mm) / $(get affine final.p95_tip_error_mm) mm | $(get mean final.mean_tip_error_mm) / $(get mean final.p95_tip_error_mm) mm |"
echo
echo "| figure | value |"
echo "|---|---|"
echo "| pretraining moves per hit / neighbour / cold episode | $(get pretrain mean_moves.hit) / $(get pretrain mean_moves.neighbour) / $(get pretrain mean_moves.cold) |"
echo "| pretraining database moves clamped | $(get pretrain db_moves_clamped {}) of $(get pretrain db_moves {}) |"
echo "| pretraining cells, wall time | $(get pretrain cells {}), $(get pretrain wall_s) s |"
echo "| reach at (700, 0, 600), simulation: pattern, moves, success | $(get reach pattern {}), $(get reach moves {}), $(get reach success {}) |"
echo "| reach at (700, 0, 600), over the twin: pattern, moves, success | $(get twin_reach pattern {}), $(get twin_reach moves {}), $(get twin_reach success {}) |"
echo "| tracking at 100 mm/s: mean / p95 error | $(get track mean_error_mm) / $(get track p95_error_mm) mm |"
echo
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
