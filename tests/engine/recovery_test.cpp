// track.on_lost: recover (engine/recovery.hpp): where the goal goes while the ball is out of view.
#include <calfree/engine/recovery.hpp>

#include <gtest/gtest.h>

namespace calfree::engine {
namespace {

const Vec3 kHome(450, 0, 600);

// a filter that has seen the ball at (750, 0, 600) moving at 100 mm/s along +y for a second
BallFilter moving_ball() {
  BallFilter f(0.1);
  for (int k = 0; k <= 100; ++k) f.update(Vec3(750, 0.01 * k * 100, 600), 0.01);
  return f;
}

// an empty database: no estimate of the ball, so the back-off starts where the tip lost it
TEST(Recovery, WithoutAReadingBacksOffFromWhereTheTipWas) {
  Recovery r({0, 150}, kHome);
  const Vec3 tip(650, 50, 600);
  EXPECT_TRUE(r.lost(BallFilter(0.1), 5.0, tip).isApprox(tip));
  EXPECT_NEAR((r.lost(BallFilter(0.1), 6.0, Vec3(0, 0, 0)) - tip).norm(), 150, 1e-9);
  EXPECT_TRUE(r.lost(BallFilter(0.1), 60, tip).isApprox(kHome));
  EXPECT_EQ(r.losses(), 1);
}

TEST(Recovery, BacksOffFromTheLastEstimateTowardHomeAndStaysThere) {
  const BallFilter ball = moving_ball();
  const Vec3 last = ball.predict(0);
  Recovery r({0, 150}, kHome);
  EXPECT_TRUE(r.lost(ball, 0, kHome).isApprox(last));
  // after 1 s: 150 mm along the line to home
  const Vec3 g = r.lost(ball, 1.0, kHome);
  EXPECT_NEAR((g - last).norm(), 150, 1e-9);
  EXPECT_NEAR((g - last).normalized().dot((kHome - last).normalized()), 1, 1e-9);
  // never past home, and home stays the goal
  EXPECT_TRUE(r.lost(ball, 100, kHome).isApprox(kHome));
  EXPECT_EQ(r.losses(), 1);  // one loss, however many cycles
}

TEST(Recovery, FollowsThePredictionFirstWhenAskedTo) {
  const BallFilter ball = moving_ball();
  Recovery r({0.3, 150}, kHome);
  // within predict_s the goal is the prediction: the ball 100 mm/s on along +y
  const Vec3 g = r.lost(ball, 0.2, kHome);
  EXPECT_NEAR(g.y() - ball.predict(0).y(), 20, 2);
  EXPECT_TRUE(g.isApprox(ball.predict(0.2)));
  // then it backs off from where the prediction stopped
  EXPECT_NEAR((r.lost(ball, 1.3, kHome) - ball.predict(0.3)).norm(), 150, 1e-9);
}

TEST(Recovery, CountsLossesAndRecoveries) {
  Recovery r({}, kHome);
  r.seen();
  EXPECT_EQ(r.recoveries(), 0);  // seen without a loss before: no recovery
  r.lost(moving_ball(), 0.1, kHome);
  r.lost(moving_ball(), 0.2, kHome);
  EXPECT_TRUE(r.is_lost());
  r.seen();
  r.seen();
  r.lost(moving_ball(), 0.1, kHome);
  EXPECT_EQ(r.losses(), 2);
  EXPECT_EQ(r.recoveries(), 1);  // the second loss lasts to the end
  EXPECT_TRUE(r.is_lost());
}

}  // namespace
}  // namespace calfree::engine
