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
  BallFilter f(0.01, 0);
  for (int k = 0; k < 50; ++k) EXPECT_EQ(f.update(reading(k * 0.01)), reading(k * 0.01));
}

TEST(BallFilter, FollowsConstantVelocityWithoutLagAndSmoothsCellJumps) {
  const double dt = 0.01;
  BallFilter f(dt, 0.1);
  double raw = 0, filtered = 0, bias_y = 0;
  int n = 0;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * dt;
    const Vec3 truth(750, 100 * t, 600 + 40 * t);
    const Vec3 estimate = f.update(reading(t));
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

}  // namespace
