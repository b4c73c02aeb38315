// track.aim (engine/aim.hpp): the view as if the ball were farther along the tip-to-ball line.
#include <calfree/engine/aim.hpp>

#include <gtest/gtest.h>

namespace calfree::engine {
namespace {

// tip at (100, 100) in both images; the ball at `a` / `b` from it, radii ra / rb px
Observation view(const Vec2& a, double ra, const Vec2& b, double rb) {
  Observation o;
  const Vec2 tip(100, 100);
  o.cameras[0] = {{true, tip, 0, 6}, {true, tip + a, 0, ra}};
  o.cameras[1] = {{true, tip, 0, 6}, {true, tip + b, 0, rb}};
  return o;
}

TEST(Aim, ShiftsEachCameraAlongItsOwnTipToBallLine) {
  // beyond a radius: aim radii farther along the line; A along u, B along the diagonal
  const Vec4 far = aimed_past(view({10, 0}, 5, {-30, 40}, 10), 0.6);
  EXPECT_NEAR(far[0], 13, 1e-12);
  EXPECT_NEAR(far[1], 0, 1e-12);
  EXPECT_NEAR(far[2], -30 - 0.6 * 10 * 0.6, 1e-12);  // 6 px along (-0.6, 0.8)
  EXPECT_NEAR(far[3], 40 + 0.6 * 10 * 0.8, 1e-12);
  // within a radius in proportion: (1 + aim) times the offset, so nothing over the tip
  const Vec4 near = aimed_past(view({2, 0}, 5, {0, 0}, 10), 0.6);
  EXPECT_NEAR(near[0], 3.2, 1e-12);
  EXPECT_EQ(near.tail<2>(), Vec2::Zero());
}

TEST(Aim, ZeroAimOrNoRadiusLeavesTheOffsets) {
  const Observation o = view({10, -4}, 5, {-3, 7}, 0);  // B's vision reports no radius
  EXPECT_EQ(aimed_past(o, 0), o.offsets_px());
  const Vec4 v = aimed_past(o, 0.6);
  EXPECT_EQ(v.tail<2>(), o.offsets_px().tail<2>());                      // B unshifted
  EXPECT_GT(v.head<2>().norm(), o.offsets_px().head<2>().norm() + 2.9);  // A: 3 px farther
  EXPECT_TRUE(v.allFinite());
}

}  // namespace
}  // namespace calfree::engine
