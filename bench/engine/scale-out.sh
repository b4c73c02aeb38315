#!/usr/bin/env bash
# bench/engine/scale-out.sh: pretraining on MPI ranks against threads, and the scale-out model of
# docs/scale-out.md with its inputs measured here.
#
#   bash bench/engine/scale-out.sh [--episodes 3000] [--rendered 60] [--reps 3] [--build build]
#
# 1. One run, alternating, --reps times: 1 rank x 1 thread, 2 ranks x 1 thread, 1 rank x 2
#    threads, 2 ranks x 2 threads (oversubscribed on 2 cores), projected cameras (the default
#    config), --episodes from empty, same seed. Medians of episodes/s and the ratios of the
#    medians; every database is compared with the first (`db export`, identical or exit 1).
# 2. Model inputs: rank 0's bytes in and out per episode and per batch (pretrain --json), the
#    pattern mix and moves per pattern, compute per episode on one thread, projected and
#    rendered (--rendered episodes of --set pretrain.vision=rendered).
# 3. The model per batch (docs/scale-out.md) for 2, 8, 64 and 512 ranks on 10 GbE: efficiency at
#    the config's batch, and the smallest batch that the model gives 90 % at.
# Needs Open MPI (scripts/install-deps.sh) and python3 for the model's arithmetic.
set -euo pipefail
cd "$(dirname "$0")/../.."
episodes=3000 rendered=60 reps=3 build=build
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --rendered) rendered="$2"; shift 2 ;;
    --reps) reps="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    *) echo "scale-out: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
bin="$build/bin/calfree"
[ -x "$bin" ] || { echo "scale-out: $bin not built" >&2; exit 2; }
command -v mpirun > /dev/null || { echo "scale-out: mpirun not found (scripts/install-deps.sh)" >&2; exit 2; }
mpi=(mpirun --oversubscribe --mca btl self,vader)
[ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run() {  # name ranks threads [extra args...]: one pretraining from empty, its JSON kept
  local name=$1 ranks=$2 threads=$3; shift 3
  local db="$work/$name.db"
  local cmd=("$bin" pretrain --no-report --json --seed 1 -t "$threads" --db "$db" "$@")
  rm -f "$db"
  if [ "$ranks" -gt 1 ]; then "${mpi[@]}" -np "$ranks" "${cmd[@]}" --mpi; else "${cmd[@]}"; fi \
    > "$work/$name.json" 2> "$work/$name.err" || { cat "$work/$name.err" >&2; exit 1; }
}

echo "scale-out: $reps x (1x1, 2x1, 1x2, 2x2) of $episodes projected episodes, alternating"
for r in $(seq 1 "$reps"); do
  for cfg in 1x1 2x1 1x2 2x2; do
    run "p${cfg}_$r" "${cfg%x*}" "${cfg#*x}" -n "$episodes"
    "$bin" db export "$work/p${cfg}_$r.db" --csv > "$work/p${cfg}_$r.csv"
    cmp -s "$work/p1x1_1.csv" "$work/p${cfg}_$r.csv" || {
      echo "scale-out: the database of $cfg (rep $r) differs from 1x1's" >&2; exit 1; }
  done
done
echo "scale-out: every database identical to 1 rank x 1 thread's"
echo "scale-out: $rendered rendered episodes on 1 rank x 1 thread (model input)"
run rendered 1 1 -n "$rendered" --set pretrain.vision=rendered

python3 - "$work" "$reps" "$episodes" << 'PY'
import json, math, statistics, sys
work, reps, episodes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
J = lambda name: json.load(open(f"{work}/{name}.json"))
rate = {c: statistics.median(J(f"p{c}_{r}")["episodes_per_s"] for r in range(1, reps + 1))
        for c in ("1x1", "2x1", "1x2", "2x2")}
print("\nthroughput, median of %d, projected, %d episodes from empty" % (reps, episodes))
for c, v in rate.items():
    print(f"  {c.replace('x', ' rank(s) x ')} thread(s): {v:8.1f} episodes/s")
print(f"  2 ranks x 1 / 1 rank x 1:  {rate['2x1'] / rate['1x1']:.2f}x")
print(f"  1 rank x 2 / 1 rank x 1:   {rate['1x2'] / rate['1x1']:.2f}x")
print(f"  2 ranks x 1 / 1 rank x 2:  {rate['2x1'] / rate['1x2']:.2f}x")
print(f"  2 ranks x 2 / 1 rank x 2:  {rate['2x2'] / rate['1x2']:.2f}x (4 workers on 2 cores)")

m = J("p2x1_1")
to0 = m["bytes_to_rank0"] / max(1, m["remote_episodes"])
from0 = m["bytes_from_rank0"] / max(1, m["batches"])
batch = episodes / m["batches"]
print("\nmodel inputs (2 ranks x 1 thread, rep 1)")
print(f"  bytes to rank 0 per episode another rank ran: {to0:.0f} B")
print(f"  bytes from rank 0 per batch (cells it changed; the start's whole database counted in): {from0:.0f} B")
print(f"  batches: {m['batches']} of {batch:.0f} episodes")
# the cost of an episode in moves, by pattern, and the mix: the tail of a batch
n = {p: m[p] for p in ("hit", "neighbour", "cold")}
moves = {p: m["mean_moves"][p] or 0 for p in n}
total = sum(n.values())
mean_moves = sum(n[p] * moves[p] for p in n) / total
max_moves = max(moves.values())
print(f"  pattern mix hit/neighbour/cold: " + " / ".join(f"{n[p] / total:.1%}" for p in n) +
      "; moves " + " / ".join(f"{moves[p]:.1f}" for p in n) + f"; mean {mean_moves:.2f}")
t_proj = 1 / rate["1x1"]
r = J("rendered")
t_rend = 1 / r["episodes_per_s"]
print(f"  compute per episode, 1 thread: projected {t_proj * 1e3:.3f} ms, rendered {t_rend * 1e3:.1f} ms "
      f"({r['episodes']} rendered episodes from empty)")

# per batch of B on N ranks: B t / N compute; a tail, the last episode of the batch, a cold one
# in the worst case, of which half is waited for on average at 2 ranks and all of it at many;
# rank 0's serial part s (merge; its commit overlaps the next batch) measured at 2 ranks; the
# gather of B * to0 bytes into rank 0's link; a binomial-tree broadcast of the changed cells
alpha, beta = 50e-6, 1.25e9  # 10 GbE: 50 us per message, 1.25 GB/s
def batch_time(N, B, t, s, tail_share):
    comp = B * t / N
    tail = tail_share(N) * t * max_moves / mean_moves
    shares = 2 * N * math.log2(max(2, B / N))  # guided shares handed out, about
    gather = B * (N - 1) / N * to0 / beta + shares * alpha
    bcast = math.ceil(math.log2(N)) * (alpha + from0 / beta) if N > 1 else 0
    return comp + tail + s + gather + bcast
tail_share = lambda N: 0 if N == 1 else min(1.0, 0.5 + 0.5 * math.log2(N) / 9)  # 1/2 at 2, 1 at 512
# s from the 2-rank measurement: what the compute, tail and links leave of its batch time
T2 = batch / rate["2x1"]
s = max(0.0, T2 - batch_time(2, batch, t_proj, 0, tail_share))
print(f"  rank 0's serial part per batch, from the 2-rank run: {s * 1e3:.2f} ms")
# where the 2-rank run's time went, as pretrain --json measures it (time_s), per batch
ts, ts1 = m["time_s"], J("p1x1_1")["time_s"]
nb = m["batches"]
print(f"  measured, 2 ranks x 1, per batch: episodes {ts['episodes'] / nb * 1e3:.2f} ms of worker "
      f"time over 2 workers (1 rank x 1: {ts1['episodes'] / nb * 1e3:.2f} ms), batch wall "
      f"{ts['batches'] / nb * 1e3:.2f} ms, workers idle within it "
      f"{(2 * ts['batches'] - ts['episodes']) / nb * 1e3:.2f} ms, between batches "
      f"{ts['between_batches'] / nb * 1e3:.2f} ms")
print("\nmodelled efficiency (speed-up / N) on 10 GbE; 'for 90 %': the smallest batch (a multiple of N) the model gives 90 % at")
eff = lambda N, b, t: (b * t + s) / (N * batch_time(N, b, t, s, tail_share))
for cams, t in (("projected", t_proj), ("rendered", t_rend)):
    for N in (2, 8, 64, 512):
        need = next((k * N for k in range(1, 5001) if eff(N, k * N, t) >= 0.9), None)
        print(f"  {cams:9s} N={N:3d}: batch {batch:.0f}: {eff(N, batch, t):6.1%}; for 90 %: " +
              (f"batch {need} ({need // N} per rank)" if need else "not within 5000 per rank"))
PY
