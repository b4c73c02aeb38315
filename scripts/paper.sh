#!/usr/bin/env bash
# The paper's experiment end to end on configs/paper.yaml (docs/paper.md explains the rig and
# the units): the database established online as in Fig. 7, Fig. 10 and 11 from that run, the
# held-out evaluation, section V's tracking, and the same online establishment over
# `calfree twin` through configs/paper-hardware.yaml. Prints the table of docs/paper.md and
# writes everything into out/paper/ (figures as PNG). A few minutes on 2 cores.
#   bash scripts/paper.sh [OUT]          (build first: bash scripts/quickstart.sh or test.sh)
#   PAPER_TWIN_EPISODES=0 bash scripts/paper.sh   skips the twin (default: 100 episodes)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${CALFREE_BIN:-build/bin/calfree}
out=${1:-out/paper}
twin_n=${PAPER_TWIN_EPISODES:-100}
cfg=configs/paper.yaml
mkdir -p "$out"
rm -f "$out"/*.db "$out"/*.db-wal "$out"/*.db-shm

# cold episodes: 300 targets into an empty database in one batch, so every one is cold
"$bin" pretrain -c "$cfg" --db "$out/cold.db" -n 300 -t 0 --set pretrain.batch=300 \
  --no-report --json > "$out/cold.json"
# Fig. 7: one target after another on one worker, each episode sees the data before it
"$bin" pretrain -c "$cfg" --db "$out/paper.db" --report "$out" --json > "$out/pretrain.json"
"$bin" eval -c "$cfg" --db "$out/paper.db" -t 0 --json > "$out/eval.json"
# section V: the ball on a circle at 25 mm/s (the config), at 50 mm/s, and with misses taken
# by SPSA iterations with c = 30, alpha = 2.0
"$bin" track -c "$cfg" --db "$out/paper.db" --report "$out" --json > "$out/track.json"
"$bin" track -c "$cfg" --db "$out/paper.db" --report "$out/track_50" --json \
  --set track.speed_mm_s=50 > "$out/track_50.json"
"$bin" track -c "$cfg" --db "$out/paper.db" --report "$out/track_spsa" --json \
  --set track.on_miss=learner > "$out/track_spsa.json"

# the same online establishment over the twin (serial line, MJPEG cameras), and in simulation
# for the same number of episodes
if [ "$twin_n" -gt 0 ]; then
  link="$out/arm"
  "$bin" twin -c "$cfg" --serial-link "$link" --http 127.0.0.1:0 --target-on-home --json \
    > "$out/twin.json" 2> "$out/twin.log" &
  twin_pid=$!
  trap 'kill $twin_pid 2>/dev/null || true' EXIT
  for _ in $(seq 100); do
    grep -q '"cameras"' "$out/twin.json" 2>/dev/null && grep -q '}' "$out/twin.json" && break
    sleep 0.1
  done
  sources=$(python3 -c "import json,sys; print('[' + ', '.join(json.load(open(sys.argv[1]))['cameras']) + ']')" "$out/twin.json")
  "$bin" pretrain -c configs/paper-hardware.yaml --db "$out/twin.db" -n "$twin_n" \
    --set robot.port="$link" --set "vision.sources=$sources" --no-report --json \
    > "$out/twin_pretrain.json"
  kill $twin_pid 2>/dev/null || true
  wait $twin_pid 2>/dev/null || true
  trap - EXIT
  "$bin" pretrain -c "$cfg" --db "$out/sim_short.db" -n "$twin_n" --set pretrain.vision=rendered \
    --no-report --json > "$out/sim_short.json"
fi

python3 - "$out" "$twin_n" <<'PY'
import json, os, sys
out, twin_n = sys.argv[1], int(sys.argv[2])
load = lambda f: json.load(open(os.path.join(out, f)))
cold, p, e, t, t50, ts = (load(f) for f in ("cold.json", "pretrain.json", "eval.json",
                                             "track.json", "track_50.json", "track_spsa.json"))
f = e["first_move"]
pct = lambda x: "n/a" if x is None else f"{100 * x:.1f} %"
rows = [
    ("cold episodes converging (J < 500), 300 into an empty database",
     f"{pct(cold['converged_rate']['cold'])} in {cold['mean_moves']['cold']:.1f} moves", ">= 90 %"),
    (f"database after the online run ({p['episodes']} episodes, one after another)",
     f"{p['cells']} data; {pct(e['hit_rate'])} of {e['targets']} held-out targets find their own "
     f"datum, {pct(e['neighbour_rate'])} one in the search area", "about 1000 data"),
    ("online run: episodes per pattern (hit / neighbour / cold)",
     f"{p['hit']} / {p['neighbour']} / {p['cold']}; converged {p['converged']} of {p['episodes']}", "-"),
    ("online run: moves per episode (hit / neighbour / cold)",
     " / ".join(f"{p['mean_moves'][k]:.1f}" if p['mean_moves'][k] is not None else "n/a"
                for k in ("hit", "neighbour", "cold")), "-"),
    ("a datum: J after the database move below the end condition (hits)",
     f"{pct(f['hit_success_rate'])} (all targets {pct(f['success_rate'])}; tip error "
     f"{f['mean_tip_error_mm']:.1f} mm mean, {f['p95_tip_error_mm']:.1f} p95)", ">= 80 % of hits"),
    ("tracking, circle at 25 mm/s (database, nearest datum on a miss)",
     f"{t['mean_error_mm']:.1f} mm mean, {t['p95_error_mm']:.1f} p95; database hits "
     f"{pct(t['db_hit_rate'])}", "<= 2 cells (22 mm)"),
    ("tracking at 50 mm/s", f"{t50['mean_error_mm']:.1f} mm mean, {t50['p95_error_mm']:.1f} p95", "-"),
    ("tracking at 25 mm/s, misses by SPSA (c = 30, alpha = 2.0)",
     f"{ts['mean_error_mm']:.1f} mm mean; database hits {pct(ts['db_hit_rate'])}", "-"),
]
if twin_n > 0:
    tw, ss = load("twin_pretrain.json"), load("sim_short.json")
    for name, r in (("twin", tw), ("simulation, rendered", ss)):
        mm = r["mean_moves"]
        rows.append((f"online, {r['episodes']} episodes, {name}",
                     f"converged {r['converged']}, hit / nbr / cold {r['hit']} / {r['neighbour']} / "
                     f"{r['cold']}, moves " + " / ".join(
                         f"{mm[k]:.1f}" if mm[k] is not None else "n/a"
                         for k in ("hit", "neighbour", "cold")) +
                     f", {r['cells']} data, {r['wall_s']:.0f} s", "same within noise"))
lines = ["| figure (configs/paper.yaml) | measured | goal |", "|---|---|---|"]
lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
lines += ["", f"Figures in {out}/: fig10_loci.png, fig11_J.png, learning_curve.png, coverage.png, "
          "tracking.png, track_50/tracking.png, track_spsa/tracking.png"]
open(os.path.join(out, "summary.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
