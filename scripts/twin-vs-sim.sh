#!/usr/bin/env bash
# The hardware path against simulation, side by side: reach, track and a short pretraining run
# over `calfree twin` (configs/hardware.yaml pointed at it, error figures from its /truth) and the
# same runs in simulation (the embedded default config), with one database.
#
#   bash scripts/twin-vs-sim.sh [BUILD_DIR] [--db FILE] [--reps N] [--targets N] [--episodes N]
#                               [--duration S] [TWIN OPTIONS ...]
#
# BUILD_DIR (default build) must hold bin/calfree. --db: the database to run from (default: a
# fresh default pretraining in a temporary folder, about 15 s); it is only read, except by the
# pretraining rows, which write copies. --reps: track runs per side (default 3; the twin's are
# not deterministic: frame timing and JPEG noise); --targets: reach targets (default 8, seeded
# draws from the config's targets box); --episodes: pretraining episodes (default 10);
# --duration: seconds of each track run (default 20). Anything else is passed to every
# `calfree twin`, to make it as slow as real hardware: --fps F, --camera-latency S,
# --camera-jitter S, --baud B, --serial-latency S, --move-speed V (docs/serial-protocol.md).
# Prints one markdown table per part; exits 1 if a run fails.
set -euo pipefail

build=build
db=""
reps=3
targets=8
episodes=10
duration=20
twin_flags=()
while (($#)); do
  case "$1" in
    --db) db="$2"; shift 2 ;;
    --reps) reps="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    --fps|--camera-latency|--camera-jitter|--baud|--serial-latency|--move-speed)
      twin_flags+=("$1" "$2"); shift 2 ;;
    -*) echo "twin-vs-sim.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) build="$1"; shift ;;
  esac
done

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
[[ "$build" = /* ]] || build="$root/$build"
bin="$build/bin/calfree"
[[ -x "$bin" ]] || { echo "twin-vs-sim.sh: no $bin; build first (bash scripts/test.sh)" >&2; exit 2; }
work="$(mktemp -d /tmp/calfree-twin-vs-sim.XXXXXX)"
trap 'pkill -TERM -f "$work/arm" 2>/dev/null || true; rm -rf "$work"' EXIT
if [[ -z "$db" ]]; then
  echo "twin-vs-sim: pretraining the default database ..." >&2
  "$bin" pretrain --db "$work/default.db" --no-report >/dev/null 2>"$work/pretrain.err" ||
    { cat "$work/pretrain.err" >&2; exit 1; }
  db="$work/default.db"
fi

python3 - "$bin" "$work" "$db" "$reps" "$targets" "$episodes" "$duration" "${twin_flags[@]}" <<'EOF'
import json, os, random, shutil, statistics, subprocess, sys, time

bin_, work, db, reps, targets, episodes, duration = sys.argv[1:8]
reps, targets, episodes, duration = int(reps), int(targets), int(episodes), float(duration)
twin_flags = sys.argv[8:]
link = os.path.join(work, "arm")
hardware_yaml = os.path.abspath("configs/hardware.yaml")


def run(args, what):
    r = subprocess.run(args, capture_output=True, text=True, cwd=work)
    if r.returncode not in (0, 1) or not r.stdout.strip().startswith("{"):
        sys.exit(f"twin-vs-sim: {what} failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    return json.loads(r.stdout)


class Twin:
    def __init__(self, *flags):
        self.p = subprocess.Popen([bin_, "twin", "--serial-link", link, "--http", "127.0.0.1:0",
                                   "--json", *twin_flags, *flags],
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        text = ""
        while True:  # its JSON, once it is ready (indented: several lines)
            line = self.p.stdout.readline()
            if not line:
                sys.exit("twin-vs-sim: calfree twin did not start")
            text += line
            if line.startswith("}"):
                break
        self.info = json.loads(text)

    def hardware(self, command):
        cams = self.info["cameras"]
        return [bin_, command, "--config", hardware_yaml, "--set", "robot.port=" + link,
                "--set", f"vision.sources=[{cams[0]},{cams[1]}]", "--set",
                "truth.url=" + self.info["truth"]]

    def place(self, t):
        import urllib.request
        base = self.info["truth"].rsplit("/", 1)[0]
        urllib.request.urlopen(urllib.request.Request(
            f"{base}/target?x={t[0]}&y={t[1]}&z={t[2]}", data=b"", method="POST")).read()

    def stop(self):
        self.p.terminate()
        self.p.wait(timeout=30)


def fmt(x, d=1):
    return "-" if x is None else f"{x:.{d}f}"


# track: the ball on the config's path, the same database
sim_t, twin_t = [], []
for _ in range(reps):
    sim_t.append(run([bin_, "track", "--db", db, "-d", str(duration), "--json", "--no-report"],
                     "track (simulation)"))
twin = Twin("--ball-path")
for _ in range(reps):
    twin_t.append(run(twin.hardware("track") + ["--db", db, "-d", str(duration), "--json",
                                                "--no-report"], "track (twin)"))
twin.stop()


def med(rows, key):
    v = [r[key] for r in rows if r.get(key) is not None]
    return statistics.median(v) if v else None


print(f"track, {duration:g} s, medians of {reps} runs (twin: {' '.join(twin_flags) or 'defaults'})\n")
print("| figure | simulation | twin |")
print("|---|---|---|")
for key, label, d in [("mean_error_mm", "mean error, mm", 1), ("p95_error_mm", "p95 error, mm", 1),
                      ("loop_hz", "loop rate, Hz", 1), ("camera_fps", "camera frames/s", 1),
                      ("db_hit_rate", "database hits", 3), ("mean_J", "mean J, px", 1)]:
    print(f"| {label} | {fmt(med(sim_t, key), d)} | {fmt(med(twin_t, key), d)} |")
print("| every run's mean error, mm | " + ", ".join(fmt(r["mean_error_mm"]) for r in sim_t) +
      " | " + ", ".join(fmt(r["mean_error_mm"]) for r in twin_t) + " |\n")

# reach: seeded targets from the targets box (the default config's: x 600..900, y -200..200,
# z 450..750), learner as configured, database left as it is
rng = random.Random(1)
pts = [(round(rng.uniform(620, 880)), round(rng.uniform(-180, 180)), round(rng.uniform(470, 730)))
       for _ in range(targets)]
twin = Twin("--target", ",".join(map(str, pts[0])))
print(f"reach from home, {targets} targets, --no-learn\n")
print("| target, mm | simulation: pattern, moves, tip error mm | twin: pattern, moves, tip error mm | moves apart |")
print("|---|---|---|---|")
apart = []
for t in pts:
    s = run([bin_, "reach", "--db", db, "--no-learn", "--json", "--target", ",".join(map(str, t))],
            "reach (simulation)")
    twin.place(t)
    w = run(twin.hardware("reach") + ["--db", db, "--no-learn", "--json"], "reach (twin)")
    apart.append(abs(s["moves"] - w["moves"]))
    print(f"| {t} | {s['pattern']}, {s['moves']}, {fmt(s['tip_error_mm'])} | "
          f"{w['pattern']}, {w['moves']}, {fmt(w['tip_error_mm'])} | {apart[-1]} |")
twin.stop()
print(f"\nmoves apart: median {statistics.median(apart)}, max {max(apart)}\n")

# pretraining: the paper's online establishment, a new ball every episode (twin) or drawn by
# the engine (simulation), from copies of the database
rows = {}
for side in ("simulation", "twin"):
    copy = os.path.join(work, f"pretrain-{side}.db")
    shutil.copyfile(db, copy)
    args = ["pretrain", "--db", copy, "-n", str(episodes), "-t", "1", "--json", "--no-report",
            "--set", "pretrain.vision="]
    t0 = time.monotonic()
    if side == "simulation":
        rows[side] = run([bin_, *args], "pretrain (simulation)")
    else:
        twin = Twin("--target-on-home")
        rows[side] = run(twin.hardware(args[0]) + args[1:], "pretrain (twin)")
        twin.stop()
    rows[side]["wall"] = time.monotonic() - t0
print(f"pretraining, {episodes} more episodes from the database, 1 thread, rendered cameras\n")
print("| figure | simulation | twin |")
print("|---|---|---|")
for key, label in [("episodes", "episodes"), ("failed", "failed"), ("hit", "database hits"),
                   ("cold", "cold starts"), ("cells", "cells after")]:
    print(f"| {label} | {rows['simulation'].get(key)} | {rows['twin'].get(key)} |")
for key, label in [("converged", "converged")]:
    print(f"| {label} | {rows['simulation'].get(key)} | {rows['twin'].get(key)} |")
for pattern in ("hit", "neighbour", "cold"):  # per pattern: null where none started so
    print(f"| moves per episode, {pattern} | {fmt(rows['simulation']['mean_moves'][pattern])} | "
          f"{fmt(rows['twin']['mean_moves'][pattern])} |")
print(f"| wall, s | {rows['simulation']['wall']:.1f} | {rows['twin']['wall']:.1f} |")
EOF
