// pretrain --mpi's hand-out (engine/shares.hpp): the shares, and how evenly a batch ends on two
// ranks of one worker each, in a simulation of the hand-out with answers that take no time.
#include <calfree/engine/shares.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <tuple>
#include <utility>
#include <vector>

namespace calfree::engine {
namespace {

TEST(Shares, FirstSharesAreAQuarterOfTheBatchAtTwoRanksAndNoneWhenTooFew) {
  EXPECT_EQ(first_share(1, 2, 100), std::make_pair(std::int64_t{0}, std::int64_t{25}));
  EXPECT_EQ(first_share(2, 3, 100), std::make_pair(std::int64_t{16}, std::int64_t{16}));
  EXPECT_EQ(first_share(2, 3, 1), std::make_pair(std::int64_t{1}, std::int64_t{0}));
}

TEST(Shares, AShareAskedForWithOneInHandIsSizedToWhatWillBeLeftWhenItStarts) {
  // 34 left, 18 in hand on one of two workers: the other takes about 18 meanwhile
  EXPECT_EQ(next_share(34, 18, 1, 2, 2), 4);
  EXPECT_EQ(next_share(34, 0, 1, 2, 2), 8);    // asked with nothing in hand
  EXPECT_EQ(next_share(3, 18, 1, 2, 2), 1);    // at least one per worker
  EXPECT_EQ(next_share(100, 4, 2, 6, 3), 15);  // 4 on 2 threads in hand, 4 others take 8: 92 / 6
  EXPECT_TRUE(hold_ask(1, 1, 2));
  EXPECT_FALSE(hold_ask(2, 1, 2));
}

// Two ranks of one worker: rank 0 takes one episode at a time, rank 1 runs shares, asking for
// its next as it starts one (held near the end, as run_batch holds it). The time at which each
// rank runs out of episodes.
std::pair<double, double> batch_ends(const std::vector<double>& cost) {
  const auto n = static_cast<std::int64_t>(cost.size());
  std::int64_t next = first_share(2, 2, n).first;
  auto [k1, count1] = first_share(1, 2, n);
  double t0 = 0, t1 = 0;
  auto run = [&](std::int64_t from, std::int64_t count) {
    for (std::int64_t j = from; j < from + count; ++j) t1 += cost[static_cast<std::size_t>(j)];
  };
  auto give = [&](std::int64_t in_hand) {
    const std::int64_t share = next_share(std::max<std::int64_t>(0, n - next), in_hand, 1, 2, 2);
    const std::int64_t k = next;
    next += share;
    return std::make_pair(k, k < n ? std::min(share, n - k) : 0);
  };
  while (count1 > 0) {
    // rank 0 takes episodes until rank 1 starts its share and asks
    while (next < n && t0 <= t1) t0 += cost[static_cast<std::size_t>(next++)];
    const bool held = hold_ask(n - next, 1, 2);
    std::pair<std::int64_t, std::int64_t> answer{n, 0};
    if (!held) answer = give(count1);
    run(k1, count1);
    // rank 0 goes on while rank 1 runs the share
    while (next < n && t0 < t1) t0 += cost[static_cast<std::size_t>(next++)];
    if (held) answer = give(0);
    std::tie(k1, count1) = answer;
  }
  while (next < n) t0 += cost[static_cast<std::size_t>(next++)];
  return {t0, t1};
}

// uniform in [0, 1) from a fixed sequence (splitmix64), the same on every standard library
struct Uniform {
  std::uint64_t state;
  double operator()() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }
};

// Over 500 batches of 100 episodes drawn by `cost`: the share of batches whose two ranks run
// out further apart than the batch's dearest episode.
template <class Cost>
double uneven_share(Cost cost) {
  Uniform u{1};
  int uneven = 0;
  const int batches = 500;
  for (int b = 0; b < batches; ++b) {
    std::vector<double> c(100);
    for (double& x : c) x = cost(u);
    const auto [t0, t1] = batch_ends(c);
    EXPECT_NEAR(t0 + t1, std::accumulate(c.begin(), c.end(), 0.0), 1e-6);  // each run once
    if (std::abs(t0 - t1) > *std::max_element(c.begin(), c.end())) ++uneven;
  }
  return static_cast<double>(uneven) / batches;
}

// The first batch: every episode cold, 1.5 to 4.5 ms: 1.4 % of these batches end further apart
// than their dearest episode. With the shares sized to what was left at the ask and asks held
// from 4 x ranks x threads left, 59 % did (seen failing so).
TEST(Shares, AColdBatchEndsOnBothRanksWithinItsDearestEpisode) {
  EXPECT_LT(uneven_share([](Uniform& u) { return 1.5 + 3 * u(); }), 0.05);
}

// Later batches: hits of 0.2 to 0.4 ms, 6 % cold episodes of 3 ms: 5.8 % end further apart than
// their dearest episode; 38 % with the old shares and hold.
TEST(Shares, AMixedBatchEndsOnBothRanksWithinItsDearestEpisode) {
  EXPECT_LT(uneven_share([](Uniform& u) { return u() < 0.06 ? 3.0 : 0.2 + 0.2 * u(); }), 0.15);
}

}  // namespace
}  // namespace calfree::engine
