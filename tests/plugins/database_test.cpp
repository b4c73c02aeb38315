// The in-memory table: running statistics, merge, exact and neighbour lookups.
#include <calfree/database.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

namespace calfree {
namespace {

Vec3 direct_mean(const std::vector<Vec3>& xs) {
  Vec3 m = Vec3::Zero();
  for (const Vec3& x : xs) m += x;
  return m / static_cast<double>(xs.size());
}

Vec3 direct_m2(const std::vector<Vec3>& xs) {
  const Vec3 m = direct_mean(xs);
  Vec3 s = Vec3::Zero();
  for (const Vec3& x : xs) s += (x - m).cwiseAbs2();
  return s;
}

TEST(Database, RunningMeanAndSpreadMatchTheDirectFormulas) {
  Database dut;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(10, 5);
  const Key k{1, -2, 3, 0};
  std::vector<Vec3> xs;
  for (int i = 0; i < 50; ++i) {
    xs.emplace_back(n(rng), n(rng), n(rng));
    dut.add(Sample{k, xs.back(), 20.0 - i * 0.1}, i);
  }
  const Cell* c = dut.find(k);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->count, 50);
  EXPECT_LT((c->mean_mm - direct_mean(xs)).norm(), 1e-9);
  EXPECT_LT((c->m2 - direct_m2(xs)).norm(), 1e-7);
  const Vec3 sd = (direct_m2(xs) / 49.0).cwiseSqrt();
  EXPECT_LT((c->spread_mm() - sd).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(c->best_J, 20.0 - 49 * 0.1);
  EXPECT_EQ(c->updated, 49);
  EXPECT_EQ(dut.samples(), 50);
}

TEST(Database, OneSampleHasNoSpreadAndItsOwnBestJ) {
  Database dut;
  dut.add(Sample{Key{}, Vec3(1, 2, 3), 4.5}, 9);
  const Cell* c = dut.find(Key{});
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->spread_mm(), Vec3::Zero());
  EXPECT_EQ(c->best_J, 4.5);
  EXPECT_EQ(c->mean_mm, Vec3(1, 2, 3));
}

TEST(Database, MergeEqualsAddingEverySampleToOneTable) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> idx(-2, 2);
  std::normal_distribution<double> n(0, 30);
  Database a, b, all;
  for (int i = 0; i < 400; ++i) {
    const Sample s{Key{idx(rng), idx(rng), idx(rng), idx(rng)}, Vec3(n(rng), n(rng), n(rng)),
                   std::abs(n(rng))};
    (i % 3 ? a : b).add(s, i);
    all.add(s, i);
  }
  a.merge(b);
  ASSERT_EQ(a.size(), all.size());
  EXPECT_EQ(a.samples(), all.samples());
  for (const auto& [k, c] : all.sorted()) {
    const Cell* m = a.find(k);
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->count, c.count);
    EXPECT_LT((m->mean_mm - c.mean_mm).norm(), 1e-9);
    EXPECT_LT((m->m2 - c.m2).norm(), 1e-6);
    EXPECT_EQ(m->best_J, c.best_J);
    EXPECT_EQ(m->updated, c.updated);
  }
}

TEST(Database, MergeRefusesAnotherGridAndSkipsEmptyCells) {
  Database a(GridSize{13, 20}), b(GridSize{10, 10});
  EXPECT_THROW(a.merge(b), std::invalid_argument);
  Database c, d;
  d.put(Key{1, 1, 1, 1}, Cell{});  // count 0
  c.add(Sample{Key{1, 1, 1, 1}, Vec3(5, 5, 5), 1}, 1);
  c.merge(d);
  EXPECT_EQ(c.find(Key{1, 1, 1, 1})->count, 1);
  EXPECT_EQ(c.find(Key{1, 1, 1, 1})->mean_mm, Vec3(5, 5, 5));
}

TEST(Database, SortedIsInKeyOrderIncludingNegativeIndices) {
  Database dut;
  std::vector<Key> keys{{0, 0, 0, 0}, {-1, 5, 2, 2}, {-1, -5, 2, 2}, {3, -3, -3, 3}, {0, 0, 0, -1}};
  for (const Key& k : keys) dut.add(Sample{k, Vec3::Zero(), 0}, 0);
  std::sort(keys.begin(), keys.end());
  const auto sorted = dut.sorted();
  ASSERT_EQ(sorted.size(), keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(sorted[i].first, keys[i]);
}

TEST(Database, KeysOutsideTheStorableRange) {
  Database dut;
  EXPECT_THROW(dut.add(Sample{Key{40000, 0, 0, 0}, Vec3::Zero(), 0}, 0), std::out_of_range);
  EXPECT_THROW(dut.put(Key{0, 0, 0, -40000}, Cell{}), std::out_of_range);
  EXPECT_EQ(dut.find(Key{40000, 0, 0, 0}), nullptr);
  dut.add(Sample{Key{32767, -32768, 0, 0}, Vec3::Zero(), 0}, 0);
  EXPECT_NE(dut.find(Key{32767, -32768, 0, 0}), nullptr);
}

TEST(Database, KeySpaceIsCellsOfBothImages) {
  EXPECT_EQ(Database(GridSize{13, 20}).key_space(), 260 * 260);
  EXPECT_EQ(Database(GridSize{10, 10}).key_space(), 10000);
}

// The reference: every cell, Chebyshev window, nearest by Euclidean distance, ties -> smallest.
std::optional<Key> brute_nearest(const std::vector<Key>& keys, const Key& q, int window) {
  std::optional<Key> best;
  long best_d2 = 0;
  for (const Key& k : keys) {
    const int d[4] = {k.ax - q.ax, k.ay - q.ay, k.bx - q.bx, k.by - q.by};
    bool inside = true;
    long d2 = 0;
    for (int v : d) {
      inside = inside && std::abs(v) <= std::max(window, 0);
      d2 += static_cast<long>(v) * v;
    }
    if (!inside) continue;
    if (!best || d2 < best_d2 || (d2 == best_d2 && k < *best)) {
      best = k;
      best_d2 = d2;
    }
  }
  return best;
}

TEST(Database, NearestMatchesBruteForceOnRandomTables) {
  std::mt19937_64 rng(3);
  // sparse tables take the cell-scan path, dense ones the window-probe path
  for (int fill : {3, 30, 300, 3000}) {
    for (int range : {3, 8}) {
      std::uniform_int_distribution<int> idx(-range, range);
      Database dut;
      std::vector<Key> keys;
      for (int i = 0; i < fill; ++i) {
        const Key k{idx(rng), idx(rng), idx(rng), idx(rng)};
        if (!dut.find(k)) keys.push_back(k);
        dut.add(Sample{k, Vec3(k.ax, k.ay, k.bx), 1.0}, i);
      }
      for (int q = 0; q < 300; ++q) {
        const Key query{idx(rng), idx(rng), idx(rng), idx(rng)};
        for (int window : {0, 1, 2, 3}) {
          const auto got = dut.nearest(query, window);
          const auto want = brute_nearest(keys, query, window);
          ASSERT_EQ(got.has_value(), want.has_value()) << "fill " << fill << " window " << window;
          if (!got) continue;
          EXPECT_EQ(got->key, *want);
          const Vec3 d(got->key.ax - query.ax, got->key.ay - query.ay, got->key.bx - query.bx);
          const double dist = std::sqrt(d.squaredNorm() + std::pow(got->key.by - query.by, 2.0));
          EXPECT_DOUBLE_EQ(got->distance, dist);
          EXPECT_EQ(got->cell.mean_mm, dut.find(got->key)->mean_mm);
        }
      }
    }
  }
}

// A query key can be anything a caller computed (a garbage pixel's key reaches the ends of int);
// distances are taken in 64 bits and such a key never indexes the table (UBSan caught the
// overflow in both lookup paths).
TEST(Database, NearestOfAKeyAtTheEndsOfInt) {
  const int lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
  for (int fill : {1, 3}) {  // 1 cell: the cell scan; 3^4 cells: the window probe
    Database dut;
    for (int a = 0; a < fill; ++a)
      for (int b = 0; b < fill; ++b)
        for (int c = 0; c < fill; ++c)
          for (int d = 0; d < fill; ++d) dut.add(Sample{Key{a, b, c, d}, Vec3::Zero(), 0}, 0);
    dut.add(Sample{Key{32767, 0, 0, 0}, Vec3(1, 2, 3), 0}, 0);
    for (const Key& q : {Key{lo, 0, 0, 0}, Key{hi, hi, hi, hi}, Key{0, lo, 0, hi}})
      EXPECT_FALSE(dut.nearest(q, 1)) << fill;
    const auto n = dut.nearest(Key{32768, 0, 0, 0}, 1);  // unstorable, but next to a stored key
    ASSERT_TRUE(n) << fill;
    EXPECT_EQ(n->key, (Key{32767, 0, 0, 0}));
    EXPECT_EQ(n->distance, 1.0);
  }
}

TEST(Database, NearestPrefersTheExactKeyThenTheSmallerKeyAmongEquals) {
  Database dut;
  dut.add(Sample{Key{1, 0, 0, 0}, Vec3(1, 0, 0), 0}, 0);
  dut.add(Sample{Key{-1, 0, 0, 0}, Vec3(-1, 0, 0), 0}, 0);
  dut.add(Sample{Key{0, 0, 0, 1}, Vec3(0, 0, 1), 0}, 0);
  auto n = dut.nearest(Key{0, 0, 0, 0}, 1);
  ASSERT_TRUE(n);
  EXPECT_EQ(n->key, (Key{-1, 0, 0, 0}));
  EXPECT_EQ(n->distance, 1.0);
  dut.add(Sample{Key{0, 0, 0, 0}, Vec3(9, 9, 9), 0}, 0);
  n = dut.nearest(Key{0, 0, 0, 0}, 1);
  ASSERT_TRUE(n);
  EXPECT_EQ(n->key, (Key{0, 0, 0, 0}));
  EXPECT_EQ(n->distance, 0.0);
  // outside the window: nothing
  EXPECT_FALSE(dut.nearest(Key{5, 5, 5, 5}, 2));
  EXPECT_TRUE(dut.nearest(Key{3, 0, 0, 0}, 2));
}

// ---- the affine answers (database.answer: affine) ----

// d = a + B p exactly, p spread over one cell's span of offsets
struct LinearMap {
  Vec3 a{20, -5, 60};
  Eigen::Matrix<double, 3, 4> b;
  LinearMap() { b << 0.8, 0.1, -0.3, 0.05, 0.0, 1.2, 0.2, -0.4, -0.5, 0.3, 0.9, 0.1; }
  Vec3 at(const Vec4& p) const { return a + b * p; }
};

Sample sample_at(const Key& k, const Vec4& p, const LinearMap& m) {
  return Sample{k, m.at(p), 10.0, p, true};
}

TEST(DatabaseAnswer, AffineRecoversALinearMapWithinACell) {
  Database db;
  AnswerOptions o;
  o.ridge_px2 = 1e-6;  // exact data: no shrinkage wanted
  db.set_answer_options(o);
  const LinearMap m;
  const Key k{2, -1, 3, 0};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-8, 8);
  for (int i = 0; i < 40; ++i)
    db.add(sample_at(k, Vec4(32 + u(rng), -16 + u(rng), 48 + u(rng), u(rng)), m), i);
  const Vec4 q(35, -20, 44, 5);
  const auto a = db.answer(k, q, 2);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->affine);
  EXPECT_EQ(a->distance, 0);
  EXPECT_EQ(a->samples, 40);
  EXPECT_LT((a->deviation_mm - m.at(q)).norm(), 1e-3);
  // the paper's mean answers with the cell mean, whatever the offsets
  o.mode = AnswerOptions::Mode::Mean;
  db.set_answer_options(o);
  const auto mean = db.answer(k, q, 2);
  ASSERT_TRUE(mean);
  EXPECT_FALSE(mean->affine);
  EXPECT_EQ(mean->deviation_mm, db.find(k)->mean_mm);
  EXPECT_GT((mean->deviation_mm - m.at(q)).norm(), 1.0);
}

TEST(DatabaseAnswer, TooFewSamplesPoolTheNeighboursWithinTheWindow) {
  Database db;
  AnswerOptions o;
  o.ridge_px2 = 1e-6;
  o.min_fit_samples = 12;
  db.set_answer_options(o);
  const LinearMap m;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-8, 8);
  // 3 samples in each cell of a 2 x 2 block of keys (16 px cells): none has enough alone
  int stamp = 0;
  for (int ax = 0; ax < 2; ++ax)
    for (int bx = 0; bx < 2; ++bx)
      for (int i = 0; i < 3; ++i) {
        const Vec4 p(16 * ax + u(rng), u(rng), 16 * bx + u(rng), u(rng));
        db.add(sample_at(Key{ax, 0, bx, 0}, p, m), stamp++);
      }
  const Vec4 q(3, 2, 18, -1);
  const auto a = db.answer(Key{0, 0, 1, 0}, q, 2);
  ASSERT_TRUE(a);
  EXPECT_TRUE(a->affine);
  EXPECT_EQ(a->cells, 4);
  EXPECT_EQ(a->samples, 12);
  EXPECT_LT((a->deviation_mm - m.at(q)).norm(), 1e-3);
  // a neighbour (no cell of its own) is answered by the same pooled model
  const auto nb = db.answer(Key{1, 1, 1, 0}, Vec4(14, 12, 15, 0), 2);
  ASSERT_TRUE(nb);
  EXPECT_GT(nb->distance, 0);
  EXPECT_TRUE(nb->affine);
  // the window bounds the pooling: window 0 finds the cell, too few samples, its mean
  const auto exact = db.answer(Key{0, 0, 1, 0}, q, 0);
  ASSERT_TRUE(exact);
  EXPECT_FALSE(exact->affine);
  EXPECT_EQ(exact->deviation_mm, db.find(Key{0, 0, 1, 0})->mean_mm);
}

TEST(DatabaseAnswer, IllConditionedFitsAndSamplesWithoutOffsetsAnswerWithTheMean) {
  Database db;
  AnswerOptions o;
  o.ridge_px2 = 0;  // no regularisation: identical offsets leave C_pp singular
  db.set_answer_options(o);
  const Key k{1, 1, 1, 1};
  for (int i = 0; i < 20; ++i)
    db.add(Sample{k, Vec3(i, 2 * i, 3), 5.0, Vec4(10, 10, 10, 10), true}, i);
  auto a = db.answer(k, Vec4(12, 9, 10, 11), 2);
  ASSERT_TRUE(a);
  EXPECT_FALSE(a->affine);
  EXPECT_EQ(a->deviation_mm, db.find(k)->mean_mm);
  // samples without offsets (a schema-1 file's, a plugin's that sets none) count in the mean only
  Database old;
  for (int i = 0; i < 20; ++i) old.add(Sample{k, Vec3(i, 0, 0), 5.0}, i);
  EXPECT_EQ(old.find(k)->fit_count, 0);
  a = old.answer(k, Vec4(1, 2, 3, 4), 2);
  ASSERT_TRUE(a);
  EXPECT_FALSE(a->affine);
  EXPECT_EQ(a->deviation_mm, old.find(k)->mean_mm);
}

TEST(DatabaseAnswer, MergedModelStatisticsEqualAddingEverySample) {
  const LinearMap m;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-8, 8);
  std::normal_distribution<double> noise(0, 3);
  std::vector<Sample> samples;
  for (int i = 0; i < 60; ++i) {
    const Vec4 p(u(rng), u(rng), u(rng), u(rng));
    samples.push_back(Sample{Key{0, 0, 0, 0}, m.at(p) + Vec3(noise(rng), noise(rng), 0), 1.0, p,
                             i % 5 != 0});  // some without offsets
  }
  Database all, a, b;
  for (int i = 0; i < 60; ++i) {
    all.add(samples[static_cast<std::size_t>(i)], i);
    (i < 25 ? a : b).add(samples[static_cast<std::size_t>(i)], i);
  }
  a.merge(b);
  const Cell &x = *all.find(Key{}), &y = *a.find(Key{});
  EXPECT_EQ(x.count, y.count);
  EXPECT_EQ(x.fit_count, 48);
  EXPECT_EQ(x.fit_count, y.fit_count);
  EXPECT_LT((x.fit_px - y.fit_px).norm(), 1e-9);
  EXPECT_LT((x.fit_mm - y.fit_mm).norm(), 1e-9);
  EXPECT_LT((x.fit_pp - y.fit_pp).norm(), 1e-7);
  EXPECT_LT((x.fit_pd - y.fit_pd).norm(), 1e-7);
  // and the same model answers
  const Vec4 q(1, 2, -3, 4);
  EXPECT_LT((all.answer(Key{}, q, 0)->deviation_mm - a.answer(Key{}, q, 0)->deviation_mm).norm(),
            1e-9);
}

}  // namespace
}  // namespace calfree
