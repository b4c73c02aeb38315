// The rendered backend: errors, what an observation carries, the images behind it.
#include <gtest/gtest.h>

#include "rendered_vision.hpp"
#include "support.hpp"

namespace calfree {
namespace {

TEST(Rendered, NeedsASimulatedRobot) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const Params p = test::make_params(RenderedVision::schema(), "vision");
  try {
    RenderedVision dut(p, {rig, robot});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "vision 'rendered' needs a simulated robot; this robot has no scene");
  }
}

TEST(Rendered, BadRenderParamsAreConfigErrors) {
  test::SceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const Params p = test::make_params(RenderedVision::schema(), "vision",
                                     {{"render.background_rgb", std::vector<double>{0, 2, 0}}});
  EXPECT_THROW(RenderedVision(p, {rig, robot}), ConfigError);
}

TEST(Rendered, ObservesBothMarkersInBothCamerasWithRobotTime) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  robot.advance(2.25);
  const CameraRig rig = test::standard_rig();
  RenderedVision dut(test::make_params(RenderedVision::schema(), "vision"), {rig, robot});
  std::array<Image, 2> images;
  EXPECT_FALSE(dut.last_images(images)) << "nothing observed yet";
  const Observation obs = dut.observe();
  EXPECT_TRUE(obs.complete());
  EXPECT_DOUBLE_EQ(obs.time_s, 2.25);
  EXPECT_GT(obs.J(), 50);
  for (const auto& v : obs.cameras) EXPECT_GT(v.target.area_px, 100);
  ASSERT_TRUE(dut.last_images(images));
  EXPECT_EQ(images[0].width, 320);
  EXPECT_EQ(images[1].height, 240);
  EXPECT_NE(images[0].bgr, images[1].bgr) << "two different viewpoints";
  // the target moves right in camera A's image when it moves to the camera's right (-y)
  robot.set_target({700, 0, 650});
  const Observation moved = dut.observe();
  EXPECT_GT(moved.cameras[0].target.px.x(), obs.cameras[0].target.px.x() + 5);
}

TEST(Rendered, TargetOutOfViewOrHiddenIsNotVisible) {
  test::SceneRobot robot({450, 0, 600}, {450, 0, 300});  // far below the tip: out of view
  const CameraRig rig = test::standard_rig();
  RenderedVision dut(test::make_params(RenderedVision::schema(), "vision"), {rig, robot});
  Observation obs = dut.observe();
  EXPECT_TRUE(obs.cameras[0].tip.visible);
  EXPECT_FALSE(obs.cameras[0].target.visible);
  EXPECT_FALSE(obs.complete());
  // a grey wall between the tip and the ball hides the ball from both cameras
  robot.set_target({800, 0, 600});
  robot.extra.push_back(test::box({650, 0, 600}, {10, 800, 800}, {0.5f, 0.5f, 0.5f}));
  obs = dut.observe();
  EXPECT_FALSE(obs.cameras[0].target.visible);
  EXPECT_FALSE(obs.cameras[1].target.visible);
  EXPECT_TRUE(obs.cameras[1].tip.visible);
}

TEST(Rendered, DetectorThresholdsComeFromParams) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  robot.extra.push_back(test::sphere({700, -60, 560}, 20, {0.1f, 0.8f, 0.1f}, "distractor"));
  const CameraRig rig = test::standard_rig();
  // a green target: the red ball is then ignored and the green one found
  const Params p =
      test::make_params(RenderedVision::schema(), "vision", {{"detector.target.hue_deg", 120.0}});
  RenderedVision green(p, {rig, robot});
  RenderedVision red(test::make_params(RenderedVision::schema(), "vision"), {rig, robot});
  const Observation g = green.observe(), r = red.observe();
  ASSERT_TRUE(g.complete() && r.complete());
  EXPECT_GT((g.cameras[0].target.px - r.cameras[0].target.px).norm(), 20);
}

}  // namespace
}  // namespace calfree
