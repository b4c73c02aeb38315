#!/usr/bin/env bash
# Where pretraining time goes: perf samples of `calfree pretrain` (configs/sim.yaml) sorted into
# rendering, projection, physics, detection, learning and engine/other, for the projected
# cameras (the default, pretrain.vision: projected) and the rendered ones.
#
#   bash scripts/profile.sh [BUILD_DIR] [--episodes N] [--rendered-episodes M] [--threads T]
#                           [--freq HZ] [--keep DIR] [--detail] [--only projected|rendered]
#   bash scripts/profile.sh --analyse DIR [--detail]   # the table again from a --keep folder
#
# BUILD_DIR (default build) must hold bin/calfree and the plugins, built RelWithDebInfo (symbols
# are needed). Each sample's call stack (perf --call-graph dwarf) is walked from the leaf to the
# root; the innermost frame that belongs to a bucket decides:
#   rendering   SceneRenderer, RenderedVision, OSMesa / Mesa / llvmpipe (and their JIT code)
#   projection  ProjectedVision (the exact projection of the `projected` cameras)
#   (a vision backend's queries of the simulated scene, such as BulletPa10::shapes(), count for
#   that backend)
#   physics     calfree::bullet_pa10 (IK, forward kinematics, collision checks, trajectories),
#               Bullet, the mock robot
#   detection   MarkerDetector, CapturedVision, OpenCV
#   learning    SPSA and the learners, Environment (grid keys, J, trace), Database,
#               DatabaseFile and SQLite
#   engine/other the engine (target sampling, merging, progress), TBB, start-up (dynamic
#               loading, plugin loading) and whatever has no owner
# Frames of generic code (libc, libstdc++, libm, Eigen, the SDK's geometry) decide nothing: a
# malloc under Ik::solve counts as physics. --detail also prints the innermost owning function of
# the largest groups and the share of time in BulletPa10::home() per caller.
set -euo pipefail

build=build
episodes=1500
rendered_episodes=60
threads=1
freq=400
keep=""
detail=0
only=""
analyse=""
while (($#)); do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --rendered-episodes) rendered_episodes="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --freq) freq="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    --detail) detail=1; shift ;;
    --only) only="$2"; shift 2 ;;
    --analyse) analyse="$2"; shift 2 ;;
    -h|--help) sed -n '2,24p' "$0"; exit 0 ;;
    -*) echo "profile.sh: unknown option $1" >&2; exit 2 ;;
    *) build="$1"; shift ;;
  esac
done

root="$(cd "$(dirname "$0")/.." && pwd)"
if [[ -n "$analyse" ]]; then
  keep="$analyse"
  runs=()
  for r in projected rendered; do [[ -f "$analyse/$r.txt" ]] && runs+=("$r"); done
fi
[[ "$build" = /* ]] || build="$root/$build"
calfree="$build/bin/calfree"
[[ -n "$analyse" || -x "$calfree" ]] || { echo "profile.sh: $calfree not found; build first" >&2; exit 2; }
command -v perf >/dev/null || { echo "profile.sh: perf not found (apt-get install linux-perf)" >&2; exit 2; }

work="${keep:-$(mktemp -d /tmp/calfree-profile.XXXXXX)}"
mkdir -p "$work"
[[ -n "$keep" ]] || trap 'rm -rf "$work"' EXIT

record() {  # NAME EPISODES [--set ...]
  local name="$1" n="$2"
  shift 2
  rm -f "$work/$name.db"*
  perf record -q -F "$freq" --call-graph dwarf,16384 -o "$work/$name.data" -- \
    "$calfree" pretrain -n "$n" -t "$threads" --db "$work/$name.db" --no-report --json "$@" \
    >"$work/$name.json" 2>"$work/$name.log"
  perf script -i "$work/$name.data" -F comm,tid,period,ip,sym,dso 2>/dev/null >"$work/$name.txt"
  rm -f "$work/$name.data"
}

if [[ -z "$analyse" ]]; then
runs=()
if [[ "$only" != rendered ]]; then
  record projected "$episodes"
  runs+=(projected)
fi
if [[ "$only" != projected ]]; then
  record rendered "$rendered_episodes" --set pretrain.vision=rendered
  runs+=(rendered)
fi
fi

python3 - "$work" "$detail" "${runs[@]}" <<'EOF'
import collections, json, re, sys

work, detail, runs = sys.argv[1], sys.argv[2] == "1", sys.argv[3:]
BUCKETS = ["rendering", "projection", "physics", "detection", "learning", "engine/other"]

# (bucket, pattern on the symbol, pattern on the DSO); the innermost matching frame wins
RULES = [
    ("rendering", r"SceneRenderer|RenderedVision", None),
    ("rendering", None, r"libOSMesa|libgallium|swrast|libLLVM|libglapi|mesa"),
    # llvmpipe's JIT-compiled shaders (LLVM announces them in /tmp/perf-PID.map)
    ("rendering", None, r"/tmp/perf-\d+\.map"),
    ("projection", r"ProjectedVision", None),
    ("physics", r"calfree::bullet_pa10::|MockRobot", None),
    ("physics", None, r"libBullet|libLinearMath"),
    ("detection", r"MarkerDetector|CapturedVision", None),
    ("detection", None, r"libopencv"),
    ("learning", r"calfree::run_spsa|calfree::run_episode\b|SpsaLearner|NeighbourSpsaLearner|"
                 r"DatabaseOnlyLearner|calfree::Environment::|calfree::Database::|"
                 r"calfree::DatabaseFile|collect_samples|calfree::Grid::", None),
    ("learning", None, r"libsqlite3"),
    ("engine/other", r"calfree::engine::|_dl_start|dl_main|_dl_open|dlopen|_dl_catch|"
                     r"_dl_relocate|_dl_fixup|_dl_runtime", None),
]
RULES = [(b, re.compile(s) if s else None, re.compile(d) if d else None) for b, s, d in RULES]


# the scene queries a vision backend makes (shapes, mount pose, marker positions) count for it
SCENE = re.compile(r"::(shapes|mount_pose|tip_marker|target)\b")
VISION = [(b, re.compile(s)) for b, s in [("rendering", r"RenderedVision"),
                                          ("projection", r"ProjectedVision")]]


def classify(frames):
    for i, (sym, _) in enumerate(frames):
        if SCENE.search(sym):
            for outer, _ in frames[i + 1:i + 4]:
                for bucket, v in VISION:
                    if v.search(outer):
                        return bucket, sym
            break
    for sym, dso in frames:
        for bucket, s, d in RULES:
            if (s and s.search(sym)) or (d and d.search(dso)):
                return bucket, sym
    return "engine/other", frames[0][0] if frames else "?"


def samples(path):
    frames, period = [], 0
    with open(path, errors="replace") as f:
        for line in f:
            if not line.strip():
                if period:
                    yield period, frames
                frames, period = [], 0
            elif line[0] not in " \t":
                parts = line.split()
                period = int(parts[2]) if len(parts) > 2 and parts[2].isdigit() else 1
            else:
                # "\t ADDR SYMBOL (DSO)": the DSO is the last parenthesised group
                head, _, dso = line.strip().rpartition(" (")
                sym = head.partition(" ")[2] if " " in head else head
                frames.append((sym, dso.rstrip(")")))
    if period:
        yield period, frames


def short(sym):
    sym = sym.replace("(anonymous namespace)", "{anon}")
    sym = re.sub(r"\(.*", "", sym)
    sym = re.sub(r"<.*>", "<>", sym)
    return sym.strip()


table, owners, homes, meta = {}, {}, {}, {}
for run in runs:
    totals, own, home = collections.Counter(), collections.Counter(), collections.Counter()
    for period, frames in samples(f"{work}/{run}.txt"):
        bucket, sym = classify(frames)
        totals[bucket] += period
        own[(bucket, short(sym))] += period
        for i, (s, _) in enumerate(frames):
            if "BulletPa10::home" in s:
                caller = next((short(c) for c, _ in frames[i + 1:]
                               if "calfree::" in c and "home" not in c), "?")
                home[caller] += period
                break
    all_ = sum(totals.values()) or 1
    table[run] = {b: 100.0 * totals[b] / all_ for b in BUCKETS}
    owners[run] = [(b, s, 100.0 * p / all_) for (b, s), p in own.most_common(15)]
    homes[run] = [(c, 100.0 * p / all_) for c, p in home.most_common()]
    with open(f"{work}/{run}.json") as f:
        js = json.load(f)
    meta[run] = (js["episodes"], js["episodes_per_s"], all_ / 1e9)

print("| share of pretraining time | " + " | ".join(runs) + " |")
print("|---|" + "---|" * len(runs))
for b in BUCKETS:
    print(f"| {b} | " + " | ".join(f"{table[r][b]:.1f} %" for r in runs) + " |")
print("| (episodes, episodes/s, CPU s sampled) | " +
      " | ".join(f"{meta[r][0]}, {meta[r][1]:.1f}/s, {meta[r][2]:.1f} s" for r in runs) + " |")
if detail:
    for r in runs:
        print(f"\n{r}: largest owners (bucket, innermost owning function, share)")
        for b, s, p in owners[r]:
            print(f"  {p:5.1f} %  {b:12s} {s}")
        print(f"{r}: BulletPa10::home() by caller")
        for c, p in homes[r]:
            print(f"  {p:5.1f} %  {c}")
EOF
