// track.remember_tip (engine/tip_memory.hpp): a tip marker a camera misses is where it last saw it.
#include <calfree/engine/tip_memory.hpp>

#include <gtest/gtest.h>

namespace calfree::engine {
namespace {

MarkerSighting seen(double u, double v, double r = 6) { return {true, Vec2(u, v), 0, r}; }
MarkerSighting unseen(const std::string& why) { return {false, Vec2::Zero(), 0, 0, why}; }

Observation view(const MarkerSighting& tip_a, const MarkerSighting& tip_b) {
  Observation o;
  o.cameras[0] = {tip_a, seen(100, 90, 20)};
  o.cameras[1] = {tip_b, seen(220, 95, 20)};
  return o;
}

TEST(TipMemory, FillsAMissedTipFromTheLastSightingOfThatCamera) {
  TipMemory m;
  Observation first = view(seen(160, 200), seen(150, 205));
  EXPECT_EQ(m.fill(first), 0);  // nothing missing
  // B's marker slips behind the ball: B's last sighting stands in, A's own is kept
  Observation hidden = view(seen(161, 201), unseen("hidden behind the target"));
  ASSERT_FALSE(hidden.complete());
  EXPECT_EQ(m.fill(hidden), 1);
  ASSERT_TRUE(hidden.complete());
  EXPECT_EQ(hidden.cameras[1].tip.px, Vec2(150, 205));
  EXPECT_TRUE(hidden.cameras[1].tip.why.empty());
  EXPECT_EQ(hidden.cameras[0].tip.px, Vec2(161, 201));
  // the newest sighting is the one kept: A's from the last view, B's from the first
  Observation both = view(unseen("hidden"), unseen("hidden"));
  EXPECT_EQ(m.fill(both), 2);
  EXPECT_EQ(both.cameras[0].tip.px, Vec2(161, 201));
  EXPECT_EQ(both.cameras[1].tip.px, Vec2(150, 205));
  EXPECT_DOUBLE_EQ(both.cameras[1].tip.radius_px, 6);
}

TEST(TipMemory, FillsNothingBeforeACameraHasSeenTheTip) {
  TipMemory m;
  Observation o = view(unseen("out of the image"), seen(150, 205));
  EXPECT_EQ(m.fill(o), 0);
  EXPECT_FALSE(o.cameras[0].tip.visible);
  EXPECT_EQ(o.cameras[0].tip.why, "out of the image");  // its reason stays for the report
  EXPECT_FALSE(o.complete());
  // nor does it touch the targets: a lost ball stays lost
  Observation ball_gone = view(seen(160, 200), seen(150, 205));
  ball_gone.cameras[1].target = unseen("out of the image, past the bottom edge");
  EXPECT_EQ(m.fill(ball_gone), 0);
  EXPECT_FALSE(ball_gone.complete());
}

}  // namespace
}  // namespace calfree::engine
