#!/usr/bin/env bash
# The main job on the embedded default config (run by scripts/quickstart.sh after the build):
# pretrain a database in simulation, evaluate it on held-out targets, track a moving ball,
# and write the figures and a summary into out/ (a fresh database each run: out/ belongs to
# this job).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CALFREE_BIN:-build/bin/calfree}
out=${1:-out}
mkdir -p "$out"
rm -f "$out"/calfree.db "$out"/calfree.db-wal "$out"/calfree.db-shm
"$bin" check --session > "$out/config.yaml"
echo "main-job: config in $out/config.yaml"
"$bin" pretrain --db "$out/calfree.db" --report "$out" --json > "$out/pretrain.json"
"$bin" eval --db "$out/calfree.db" --json > "$out/eval.json"
# the paper's cell-mean answers on the same database, for comparison
"$bin" eval --db "$out/calfree.db" --json --set database.answer=mean > "$out/eval_mean.json"
"$bin" track --db "$out/calfree.db" --report "$out" --json > "$out/track.json"
# the same task with the ball twice as fast (figure and trace in out/track_fast/)
"$bin" track --db "$out/calfree.db" --report "$out/track_fast" --json \
  --set track.speed_mm_s=200 > "$out/track_fast.json"
"$bin" db stats "$out/calfree.db" --json > "$out/db_stats.json"
python3 - "$out" <<'PY' || true
import json, sys, os
out = sys.argv[1]
p = json.load(open(os.path.join(out, "pretrain.json")))
e = json.load(open(os.path.join(out, "eval.json")))
em = json.load(open(os.path.join(out, "eval_mean.json")))
t = json.load(open(os.path.join(out, "track.json")))
tf = json.load(open(os.path.join(out, "track_fast.json")))
lines = [
    "# calfree main job",
    "",
    f"- pretraining: {p['episodes']} episodes in {p['wall_s']:.1f} s ({p['episodes_per_s']:.1f}/s, {p['threads']} threads); "
    f"hit {p['hit']}, neighbour {p['neighbour']}, cold {p['cold']}, failed {p['failed']}",
    f"- database: {p['cells']} cells",
    f"- held-out evaluation ({e['targets']} targets, the database alone): exact hit {100*e['hit_rate']:.1f} %, "
    f"neighbour {100*e['neighbour_rate']:.1f} %, miss {100*e['miss_rate']:.1f} %; "
    f"database moves clamped {100*e['first_move']['clamped_rate']:.1f} %",
    f"  - answers (affine, the default; the paper's cell mean in brackets): after the first database move "
    f"success {100*e['first_move']['success_rate']:.1f} % ({100*em['first_move']['success_rate']:.1f} %), "
    f"tip error mean {e['first_move']['mean_tip_error_mm']:.1f} mm ({em['first_move']['mean_tip_error_mm']:.1f}), "
    f"p95 {e['first_move']['p95_tip_error_mm']:.1f} mm ({em['first_move']['p95_tip_error_mm']:.1f}); "
    f"after at most 4 database moves success {100*e['final']['success_rate']:.1f} % ({100*em['final']['success_rate']:.1f} %) "
    f"in {e['final']['mean_moves']:.2f} moves ({em['final']['mean_moves']:.2f}), "
    f"tip error mean {e['final']['mean_tip_error_mm']:.1f} mm ({em['final']['mean_tip_error_mm']:.1f})",
    f"- pretraining moves per episode: hit {p['mean_moves']['hit']:.1f}, neighbour {p['mean_moves']['neighbour']:.1f}, "
    f"cold {p['mean_moves']['cold']:.1f}; database moves clamped {p['db_moves_clamped']} of {p['db_moves']}",
    f"- tracking ({t['ball_speed_mm_s']:.0f} mm/s ball, {t['loop_hz']:.0f} Hz): mean error {t['mean_error_mm']:.1f} mm, "
    f"p95 {t['p95_error_mm']:.1f} mm, database hits {100*t['db_hit_rate']:.1f} %, {t['cycle_ms']:.3f} ms compute per cycle",
    f"- tracking ({tf['ball_speed_mm_s']:.0f} mm/s ball, {tf['loop_hz']:.0f} Hz): mean error {tf['mean_error_mm']:.1f} mm, "
    f"p95 {tf['p95_error_mm']:.1f} mm, database hits {100*tf['db_hit_rate']:.1f} %, {tf['cycle_ms']:.3f} ms compute per cycle",
    "",
    "Figures: learning_curve.png, coverage.png, fig10_loci.png, fig11_J.png, tracking.png, "
    "track_fast/tracking.png",
]
open(os.path.join(out, "summary.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
echo "main-job: results in $out/"
