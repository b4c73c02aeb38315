// The tracking loop's ball estimate (engine/include/calfree/engine/ball_filter.hpp).
#include <calfree/engine/ball_filter.hpp>

#include <gtest/gtest.h>

#include <cmath>

using calfree::Vec3;
using calfree::engine::BallFilter;

namespace {

// A ball at constant velocity, read through 10 mm cells: the reading is the position rounded to
// the cell grid, as the database's cell means are.
Vec3 reading(double t) {
  const Vec3 truth(750, 100 * t, 600 + 40 * t);
  return (truth / 10).array().round().matrix() * 10;
}

TEST(BallFilter, WithoutTimeConstantPassesReadingsThrough) {
  BallFilter f(0);
  for (int k = 0; k < 50; ++k) EXPECT_EQ(f.update(reading(k * 0.01), 0.01), reading(k * 0.01));
}

TEST(BallFilter, FollowsConstantVelocityWithoutLagAndSmoothsCellJumps) {
  const double dt = 0.01;
  BallFilter f(0.1);
  double raw = 0, filtered = 0, bias_y = 0;
  int n = 0;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * dt;
    const Vec3 truth(750, 100 * t, 600 + 40 * t);
    const Vec3 estimate = f.update(reading(t), dt);
    if (t < 2) continue;  // settled after 20 time constants
    raw += (reading(t) - truth).norm();
    filtered += (estimate - truth).norm();
    bias_y += estimate.y() - truth.y();
    ++n;
  }
  // no lag: the mean signed error along the motion stays well inside one cell
  EXPECT_LT(std::abs(bias_y / n), 1.0);
  // the cell jumps (a rounding error of up to 5 mm per axis) are smoothed
  EXPECT_LT(filtered / n, 0.6 * raw / n);
}

// Over the hardware path a reading comes per camera frame (25 fps), not per control period
// (100 Hz): the filter must learn the ball's velocity in the same robot time either way. Tuned
// per reading, it took four times as long at 25 Hz and trailed a 100 mm/s ball by tens of mm.
TEST(BallFilter, SettlesInTheSameTimeWhateverTheReadingRate) {
  auto lag_after = [](double dt, double t_end) {
    BallFilter f(0.1);
    Vec3 estimate = Vec3::Zero();
    double t = 0;
    for (; t <= t_end + 1e-9; t += dt) estimate = f.update(Vec3(750, 100 * t, 600), dt);
    return 100 * (t - dt) - estimate.y();  // mm behind the ball, along its motion
  };
  for (double dt : {0.01, 0.04}) {
    SCOPED_TRACE("reading every " + std::to_string(dt) + " s");
    EXPECT_LT(std::abs(lag_after(dt, 1.0)), 2.0);  // 10 time constants: settled
  }
}

// A repeated reading at the same time (no time passed) changes nothing.
TEST(BallFilter, AReadingWithoutElapsedTimeLeavesTheEstimate) {
  BallFilter f(0.1);
  f.update(Vec3(750, 0, 600), 0.01);
  const Vec3 e = f.update(Vec3(750, 10, 600), 0.01);
  EXPECT_EQ(f.update(Vec3(750, 50, 600), 0.0), e);
}

// The first reading after the ball was out of view for a while (here 0.6 s) restarts the
// filter there at rest: taken as a step of the old motion, the jump became a velocity of
// hundreds of mm/s, and the goal ran off past a ball that had stopped.
TEST(BallFilter, RestartsAtRestAfterTheBallWasOutOfView) {
  BallFilter f(0.1);
  for (int k = 0; k <= 100; ++k) f.update(Vec3(750, k, 600), 0.01);  // 100 mm/s along +y
  const Vec3 found(700, 20, 650);
  EXPECT_EQ(f.update(found, 0.6), found);
  Vec3 estimate = found;
  for (int k = 0; k < 50; ++k) estimate = f.update(found, 0.01);  // the ball stays there
  EXPECT_LT((estimate - found).norm(), 1.0);
  EXPECT_LT(f.predict(0.5).y() - found.y(), 1.0);  // no velocity left over
}

}  // namespace
