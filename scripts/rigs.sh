#!/usr/bin/env bash
# Calibration-free on rigs the defaults were not tuned for: for each rig config (default: every
# tests/rigs/*.yaml, each the embedded default with one thing changed), pretrain a database from
# nothing, rate it on held-out targets and track the 100 mm/s ball, all with the rig's own config
# and no other tuning; then one markdown row per rig.
#
#   bash scripts/rigs.sh [BUILD_DIR] [--episodes N] [--duration S] [--keep DIR [--reuse]]
#                        [--set KEY=VALUE ...] [RIG.yaml ... | default ...]
#
# BUILD_DIR (default build) must hold bin/calfree. --episodes: pretraining episodes (default: each
# config's pretrain.episodes, 20000); --duration: seconds of tracking (default: track.duration_s,
# 20); --keep: keep the databases and JSON there (default: a temporary folder, removed);
# --reuse: take the databases already in --keep's folder instead of pretraining again; --set:
# passed to every command of every rig (to try a setting on all rigs at once). The row's
# columns are the goals of issue 15: held-out hits + neighbours (eval), first-move success
# (eval), tracking mean error and the share of cycles with the ball out of a camera, losses and
# recoveries (track). `default` is the embedded config, for comparison. Exits 1 if a run fails.
set -euo pipefail

build=build
episodes=()
duration=()
keep=""
reuse=0
sets=()
rigs=()
while (($#)); do
  case "$1" in
    --episodes) episodes=(-n "$2"); shift 2 ;;
    --duration) duration=(-d "$2"); shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    --reuse) reuse=1; shift ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    -*) echo "rigs.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *.yaml|default) rigs+=("$1"); shift ;;
    *) build="$1"; shift ;;
  esac
done
here="$(cd "$(dirname "$0")/.." && pwd)"
calfree="$(cd "$build" && pwd)/bin/calfree"
[[ -x "$calfree" ]] || { echo "rigs.sh: no $calfree (build first)" >&2; exit 2; }
((${#rigs[@]})) || rigs=(default "$here"/tests/rigs/*.yaml)
if [[ -n "$keep" ]]; then
  mkdir -p "$keep"; work="$(cd "$keep" && pwd)"
else
  work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
fi

field() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

echo "| rig | held-out hits + neighbours | first-move success | tracking mean error | lost fraction | losses / recovered |"
echo "|---|---|---|---|---|---|"
for rig in "${rigs[@]}"; do
  name="$(basename "$rig" .yaml)"
  config=()
  [[ "$rig" == default ]] || config=(-c "$rig")
  db="$work/$name.db"
  if ((reuse == 0)) || [[ ! -f "$db" ]]; then
    rm -f "$db"
    "$calfree" pretrain "${config[@]}" "${sets[@]}" "${episodes[@]}" --db "$db" --no-report \
      --json > "$work/$name.pretrain.json" 2> "$work/$name.log"
  fi
  "$calfree" eval "${config[@]}" "${sets[@]}" --db "$db" --json > "$work/$name.eval.json" \
    2>> "$work/$name.log"
  "$calfree" track "${config[@]}" "${sets[@]}" "${duration[@]}" --db "$db" --no-report --json \
    > "$work/$name.track.json" 2>> "$work/$name.log"
  e="$work/$name.eval.json" t="$work/$name.track.json"
  printf '| %s | %.1f %% | %.1f %% | %.1f mm | %.1f %% | %s / %s |\n' "$name" \
    "$(field "$e" "100 * (d['hit_rate'] + d['neighbour_rate'])")" \
    "$(field "$e" "100 * d['first_move']['success_rate']")" \
    "$(field "$t" "d['mean_error_mm']")" "$(field "$t" "100 * d['lost_fraction']")" \
    "$(field "$t" "d['losses']")" "$(field "$t" "d['recoveries']")"
done
