#!/usr/bin/env bash
# The table of performance figures the README quotes: every benchmark in bench/ and the main
# job's measurements, printed as ONE markdown table (what | median | command) with the machine
# it ran on. docs/performance.md explains each figure and how it is measured.
#
#   bash scripts/figures.sh [BUILD_DIR] [--quick] [--keep DIR]
#
# BUILD_DIR (default build) is configured if needed (RelWithDebInfo, benchmarks on) and the
# program, the plugins and the benchmark programs are built in it. --quick: a smoke run (one
# short repetition of everything, small sizes; its figures are not for quoting). --keep DIR:
# keep the raw outputs (Google Benchmark JSON, pretrain_bench JSON, the database, eval and
# track JSON) in DIR. Takes about 6 minutes on the quiet 2-core reference machine; --quick well under
# one.
#
# Medians: Google Benchmark figures are the median of 5 repetitions (CPU time per iteration,
# which other processes on the machine disturb less than wall time; frame rates with several
# threads are wall clock); pretraining throughput is the median of 3 repetitions, with 1 and 2
# threads alternating in one run so their ratio compares like with like; eval and track run once
# (their outcomes are deterministic; track's compute per cycle is the median over its cycles).
set -euo pipefail

build=build
quick=0
keep=""
while (($#)); do
  case "$1" in
    --quick) quick=1; shift ;;
    --keep) keep="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    -*) echo "figures.sh: unknown option $1" >&2; exit 2 ;;
    *) build="$1"; shift ;;
  esac
done

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
[[ "$build" = /* ]] || build="$root/$build"
work="${keep:-$(mktemp -d /tmp/calfree-figures.XXXXXX)}"
mkdir -p "$work"
[[ -n "$keep" ]] || trap 'rm -rf "$work"' EXIT
start=$(date +%s)
load_before=$(cut -d' ' -f1-3 /proc/loadavg)  # other work on the machine skews every figure

# ---- build what is measured ----
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCALFREE_BUILD_BENCHMARKS=ON >/dev/null
fi
benches=(learning_database_bench learning_spsa_bench vision_bench bullet_pa10_bench
         calfree_serial_bench pretrain_bench)
plugins=(bullet_pa10 mock serial rendered projected captured spsa neighbour_spsa database_only)
cmake --build "$build" -j"$(nproc)" --target calfree "${benches[@]}" \
      "${plugins[@]/#/calfree_plugin_}" >"$work/build.log" 2>&1 ||
  { tail -30 "$work/build.log" >&2; echo "figures.sh: build failed" >&2; exit 1; }
bin="$build/bin"

if ((quick)); then
  gb=(--benchmark_repetitions=1 --benchmark_min_time=0.01)
  pb=(--episodes 200 --rendered-episodes 20 --reps 1)
  main_n=(-n 1000); eval_n=(-n 20); track_d=(-d 2)
else
  gb=(--benchmark_repetitions=5)
  pb=(--episodes 1500 --rendered-episodes 1500 --reps 3)
  main_n=(); eval_n=(); track_d=()
fi

# ---- Google Benchmarks ----
for b in learning_database_bench learning_spsa_bench vision_bench bullet_pa10_bench \
         calfree_serial_bench; do
  echo "figures: $b" >&2
  "$bin/$b" "${gb[@]}" --benchmark_report_aggregates_only=true \
    --benchmark_out="$work/$b.json" --benchmark_out_format=json >/dev/null 2>"$work/$b.log" ||
    { cat "$work/$b.log" >&2; exit 1; }
done

# ---- end-to-end pretraining throughput, 1 and 2 threads ----
echo "figures: pretrain_bench ${pb[*]}" >&2
"$bin/pretrain_bench" "${pb[@]}" --json >"$work/pretrain_bench.json" 2>"$work/pretrain_bench.log"

# ---- the main job's measurements on a database made here ----
db="$work/figures.db"
rm -f "$db" "$db"-wal "$db"-shm
echo "figures: calfree pretrain ${main_n[*]}" >&2
"$bin/calfree" pretrain "${main_n[@]}" --db "$db" --no-report --json >"$work/pretrain.json" \
  2>"$work/pretrain.log"
echo "figures: calfree eval, calfree track" >&2
"$bin/calfree" eval "${eval_n[@]}" --db "$db" --json >"$work/eval.json" 2>"$work/eval.log"
"$bin/calfree" track "${track_d[@]}" --db "$db" --no-report --json >"$work/track.json" \
  2>"$work/track.log"

end=$(date +%s)
python3 - "$work" "$quick" "$((end - start))" "$load_before" <<'EOF'
import json, os, platform, sys

work, quick, elapsed, load = sys.argv[1], sys.argv[2] == "1", int(sys.argv[3]), sys.argv[4]
rows = []


def row(what, figure, command):
    rows.append((what, figure, command))


def gbench(name):
    with open(os.path.join(work, name + ".json")) as f:
        data = json.load(f)["benchmarks"]
    out = {}
    for b in data:
        agg = b.get("aggregate_name", "")
        if agg and agg != "median":
            continue
        out[b["run_name"]] = b
    return out


def num(v, spec=".1f"):
    return "n/a" if v is None else format(v, spec)


def t(b, key="cpu_time"):
    v, unit = b[key], b["time_unit"]
    us = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[unit] * v
    if us < 1:
        return f"{us * 1000:.0f} ns"
    if us < 1000:
        return f"{us:.3g} us"
    return f"{us / 1000:.3g} ms"


reps = "one repetition" if quick else "medians of 5 repetitions"
db = gbench("learning_database_bench")
sp = gbench("learning_spsa_bench")
vi = gbench("vision_bench")
pa = gbench("bullet_pa10_bench")
se = gbench("calfree_serial_bench")
with open(os.path.join(work, "pretrain_bench.json")) as f:
    pb = json.load(f)
with open(os.path.join(work, "pretrain.json")) as f:
    pt = json.load(f)
with open(os.path.join(work, "eval.json")) as f:
    ev = json.load(f)
with open(os.path.join(work, "track.json")) as f:
    tr = json.load(f)

# pretraining throughput
for v in pb["visions"]:
    r = {x["threads"]: x for x in v["runs"]}
    name = v["vision"]
    cmd = f"`pretrain_bench --episodes {v['episodes']} --reps {pb['reps']}`" if name == "projected" \
        else f"`pretrain_bench --rendered-episodes {v['episodes']} --reps {pb['reps']}`"
    if 1 in r and 2 in r:
        fig = (f"{r[1]['median_episodes_per_s']:.1f} episodes/s on 1 thread, "
               f"{r[2]['median_episodes_per_s']:.1f} on 2: **{v['ratio_2_over_1']:.2f}x**; "
               f"{r[1]['median_cpu_ms_per_episode']:.2f} ms CPU per episode; cores used "
               f"{r[1]['median_cores_used']:.2f} / {r[2]['median_cores_used']:.2f}")
    else:
        fig = ", ".join(f"{x['median_episodes_per_s']:.1f} episodes/s on {t_} threads"
                        for t_, x in r.items())
    row(f"pretraining, {name} cameras, {v['episodes']} episodes from empty", fig, cmd)
# rendered against projected pretraining, 1 thread, the same episodes in the same run
rate = {(v["vision"], v["episodes"]): {x["threads"]: x for x in v["runs"]} for v in pb["visions"]}
if "rendered_over_projected" in pb:
    n = pb["rendered_over_projected"]["episodes"]
    p1, r1 = rate[("projected", n)].get(1), rate[("rendered", n)].get(1)
    if p1 and r1:
        row(f"pretraining, rendered / projected cameras, the same {n} episodes from empty, "
            "1 thread, same run",
            f"{100 * r1['median_episodes_per_s'] / p1['median_episodes_per_s']:.2f} % "
            f"({r1['median_episodes_per_s']:.1f} / {p1['median_episodes_per_s']:.1f} "
            f"episodes/s); {r1['median_cpu_ms_per_episode']:.1f} / "
            f"{p1['median_cpu_ms_per_episode']:.2f} ms CPU per episode",
            f"`pretrain_bench --rendered-episodes {n}` (both visions)")

row(f"main-job pretraining, {pt['episodes']} episodes, {pt['threads']} threads",
    f"{pt['wall_s']:.1f} s ({pt['episodes_per_s']:.0f} episodes/s), {pt['cells']} cells; "
    f"hit {pt['hit']}, neighbour {pt['neighbour']}, cold {pt['cold']}, failed {pt['failed']}; "
    f"moves per hit / neighbour / cold episode {num(pt['mean_moves']['hit'])} / "
    f"{num(pt['mean_moves']['neighbour'])} / {num(pt['mean_moves']['cold'])}",
    "`calfree pretrain --db F --json`")
row(f"held-out evaluation, {ev['targets']} targets, rendered cameras",
    f"exact hit {100 * ev['hit_rate']:.1f} %, neighbour {100 * ev['neighbour_rate']:.1f} %, "
    f"miss {100 * ev['miss_rate']:.1f} %; first database move: success "
    f"{100 * ev['first_move']['success_rate']:.1f} %, tip error mean "
    f"{num(ev['first_move']['mean_tip_error_mm'])} mm, p95 "
    f"{num(ev['first_move']['p95_tip_error_mm'])} mm; after at most 4 database moves: success "
    f"{100 * ev['final']['success_rate']:.1f} % in {num(ev['final']['mean_moves'], '.2f')} moves",
    "`calfree eval --db F --json`")
row(f"tracking, ball at {tr['ball_speed_mm_s']:.0f} mm/s, rendered cameras",
    f"mean error {num(tr['mean_error_mm'])} mm, p95 {num(tr['p95_error_mm'])} mm, "
    f"{num(tr['loop_hz'], '.0f')} Hz, {num(tr['cycle_ms'], '.2f')} ms compute per cycle, "
    f"database hits {100 * tr['db_hit_rate']:.1f} %",
    "`calfree track --db F --json`")

# module benchmarks
B = "`learning_database_bench`"
row("database exact lookup, 1000 / 100000 cells",
    f"{t(db['BM_Find/1000'])} / {t(db['BM_Find/100000'])}", B)
row("neighbour search, window 2 (sim.yaml), 1000 / 100000 cells",
    f"{t(db['BM_Nearest/1000/2'])} / {t(db['BM_Nearest/100000/2'])}", B)
row("neighbour search, window 1 / 3, 1000 cells",
    f"{t(db['BM_Nearest/1000/1'])} / {t(db['BM_Nearest/1000/3'])}", B)
row("sample merge into a cell", t(db["BM_Add"]), B)
row("SQLite batch commit, 100 / 1000 cells",
    f"{t(db['BM_CommitBatch/100'])} / {t(db['BM_CommitBatch/1000'])}", B)
S = "`learning_spsa_bench`"
row("one SPSA iteration (2 moves, 2 observations), kinematic PA-10, projected",
    t(sp["BM_SpsaIteration_Pa10"]), S)
row("one SPSA iteration, ideal arm (learner + Environment + projection only)",
    t(sp["BM_SpsaIteration_IdealArm"]), S)
V = "`vision_bench`"
row("marker detection, one 320 x 240 image, sphere fit / centroid",
    f"{t(vi['BM_Detector/0'])} / {t(vi['BM_Detector/1'])}", V)
row("observe(), two 320 x 240 cameras: rendered (render + detect)", t(vi["BM_RenderedObserve"]), V)
row("observe(): projected (exact projection, occlusion)", t(vi["BM_ProjectedObserve"]), V)
row("observe(): captured, replaying PNG / MJPEG recordings",
    f"{t(vi['BM_CapturedObserve/0'])} / {t(vi['BM_CapturedObserve/1'])}", V)
f1 = vi["BM_RenderFrames/real_time/threads:1"]["items_per_second"]
f2 = vi["BM_RenderFrames/real_time/threads:2"]["items_per_second"]
row("rendering alone, frames/s (wall) with 1 / 2 threads",
    f"{f1:.0f} / {f2:.0f} ({f2 / f1:.2f}x)", V)
P = "`bullet_pa10_bench`"
row("50 mm move_by, dynamics full / kinematic",
    f"{t(pa['BM_MoveBy50mm_Full'])} / {t(pa['BM_MoveBy50mm_Kinematic'])}", P)
row("IK solve, 50 mm goal", t(pa["BM_Ik50mm"]), P)
row("collision check: bounds answer / Bullet answers",
    f"{t(pa['BM_CollisionCheck/0'])} / {t(pa['BM_CollisionCheck/1'])}", P)
row("serial round trip over a pseudo-terminal: state / 1 mm move (wall)",
    f"{t(se['BM_StateRoundTrip/real_time'], 'real_time')} / "
    f"{t(se['BM_MoveRoundTrip/real_time'], 'real_time')}", "`calfree_serial_bench`")

cpu = "?"
with open("/proc/cpuinfo") as f:
    for line in f:
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
osname = platform.platform()
try:
    with open("/etc/os-release") as f:
        for line in f:
            if line.startswith("PRETTY_NAME="):
                osname = line.split("=", 1)[1].strip().strip('"')
except OSError:
    pass

busy = [f"{v['vision']} {x['threads']} thread(s): {x['median_cores_used']:.2f}"
        for v in pb["visions"] for x in v["runs"]
        if x.get("median_cores_used", x["threads"]) < 0.85 * x["threads"]]
if quick:
    print("**--quick smoke run: sizes and repetitions too small to quote.**\n")
print("| what | median | command |")
print("|---|---|---|")
for w, fig, cmd in rows:
    print(f"| {w} | {fig} | {cmd} |")
print()
print(f"Machine: {os.cpu_count()} cores ({cpu}), {osname}, kernel {platform.release()}; "
      f"load average before the run {load}; `bash scripts/figures.sh` took {elapsed} s. "
      f"Benchmarks: {reps}, CPU time unless marked wall.")
if busy:
    print(f"\n**The machine was busy: pretraining got fewer cores than threads ({'; '.join(busy)} "
          "cores used). Do not quote the throughput rows of this run; run again when it is quiet.**")
EOF
