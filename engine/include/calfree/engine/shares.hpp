// How rank 0 shares out a batch's episodes among the ranks of `pretrain --mpi` (guided
// scheduling; pretrain.cpp's run_batch, docs/scale-out.md). Which rank runs an episode changes
// nothing in it, so these decide only how long the ranks wait for each other.
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>

namespace calfree::engine {

// Rank r's (r >= 1) first share of a batch of n episodes on `ranks` ranks: [start, start +
// count). As guided scheduling's first answer would be (a quarter of the batch at 2 ranks), and
// known to every rank without a message, so no rank waits at the batch's start; count 0 for a
// rank the batch is too small for (it asks as usual, and is told there is no more).
inline std::pair<std::int64_t, std::int64_t> first_share(int r, int ranks, std::int64_t n) {
  const std::int64_t share = std::max<std::int64_t>(1, n / (2 * ranks));
  const std::int64_t start = std::min(n, (r - 1) * share);
  return {start, std::min(share, n - start)};
}

// The size of the next share for a rank of `their_threads` workers that asks with `in_hand`
// episodes still to run (0: it waits for the answer), `left` episodes not yet handed out, and
// `all_workers` workers over every rank: what will be left when the rank starts the share, over
// 2 x ranks, and at least one episode per worker. The rank starts it when the share in hand
// ends; meanwhile every other worker takes about as many episodes as each of its own. Sized to
// what was left at the ask, a cold first batch (55 moves an episode against 9) kept rank 1
// busy 15 ms after rank 0 had run out. The caller caps it at `left`.
inline std::int64_t next_share(std::int64_t left, std::int64_t in_hand, std::int64_t their_threads,
                               std::int64_t all_workers, int ranks) {
  const std::int64_t ahead = in_hand * (all_workers - their_threads) / their_threads;
  return std::max(their_threads, (left - ahead) / (2 * ranks));
}

// Whether an ask made with a share in hand is held until that share's results are back: with
// fewer episodes left than one for each of ranks x its threads workers, one more given early
// would keep the rank busy after the others. (Held from 4 x as many, rank 1 waited a round trip
// for each of its last shares: 3386 against 3410 episodes/s, paired, 2 ranks x 1.)
inline bool hold_ask(std::int64_t left, std::int64_t their_threads, int ranks) {
  return left < ranks * their_threads;
}

}  // namespace calfree::engine
