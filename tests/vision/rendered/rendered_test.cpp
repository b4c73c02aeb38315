// The rendered backend: errors, what an observation carries, the images behind it.
#include <gtest/gtest.h>

#include "rendered_vision.hpp"
#include "support.hpp"

#include <random>

namespace calfree {
namespace {

TEST(Rendered, NeedsASimulatedRobot) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const Params p = test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision");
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
  const Params p = test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision",
                                     {{"render.background_rgb", std::vector<double>{0, 2, 0}}});
  EXPECT_THROW(RenderedVision(p, {rig, robot}), ConfigError);
}

TEST(Rendered, ObservesBothMarkersInBothCamerasWithRobotTime) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  robot.advance(2.25);
  const CameraRig rig = test::standard_rig();
  RenderedVision dut(test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
                     {rig, robot});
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
  RenderedVision dut(test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
                     {rig, robot});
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
  const Params p = test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision",
                                     {{"detector.target.hue_deg", 120.0}});
  RenderedVision green(p, {rig, robot});
  RenderedVision red(test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
                     {rig, robot});
  const Observation g = green.observe(), r = red.observe();
  ASSERT_TRUE(g.complete() && r.complete());
  EXPECT_GT((g.cameras[0].target.px - r.cameras[0].target.px).norm(), 20);
}

// render.markers_only (the default) draws only the boxes around the shapes that can look like a
// marker and leaves the rest background: the detector's masks, and so every sighting, must be
// those of the whole frames, exactly. Random rigs and poses, with what could break it: a white
// link (marker-coloured, so boxed too) and a small red ball (boxed) that the detector must weigh
// against the markers as it does in the whole frame, a grey plate that may hide either marker,
// and the floor under everything. last_images() gives the whole frames either way.
TEST(Rendered, MarkersOnlyGivesTheSightingsOfTheWholeFrames) {
  Rng rng(episode_seed(2026, 0));
  std::uniform_real_distribution<double> u(-1, 1);
  int sightings = 0, seen = 0;
  for (int r = 0; r < 6; ++r) {
    const CameraRig rig = test::random_rig(rng);
    test::SceneRobot robot;
    RenderedVision boxes(
        test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
        {rig, robot});
    RenderedVision whole(test::make_params(calfree::schema_of<RenderedVision::Parameters>(),
                                           "vision", {{"render.markers_only", false}}),
                         {rig, robot});
    for (int i = 0; i < 20; ++i) {
      const Vec3 tip(450 + 200 * u(rng), 150 * u(rng), 600 + 150 * u(rng));
      robot.set_tip(tip);
      robot.set_target(tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
      robot.extra = {
          test::box(tip + Vec3(120 + 100 * u(rng), 120 * u(rng), -80), {40, 40, 120},
                    {0.95f, 0.95f, 0.95f}, "link"),
          test::sphere(tip + Vec3(300, 150 * u(rng), -120), 8, {0.9f, 0.05f, 0.05f}, "distractor"),
          test::box(tip + Vec3(60 + 40 * u(rng), 60 * u(rng), 30 * u(rng)), {5, 30, 30},
                    {0.5f, 0.5f, 0.5f}, "plate"),
          test::box({0, 0, -50}, {10000, 10000, 100}, {0.3f, 0.3f, 0.3f}, "floor")};
      const Observation a = boxes.observe(), b = whole.observe();
      for (int c = 0; c < 2; ++c)
        for (const auto m : {&CameraView::tip, &CameraView::target}) {
          const MarkerSighting &x = a.cameras[c].*m, &y = b.cameras[c].*m;
          SCOPED_TRACE("rig " + std::to_string(r) + " pose " + std::to_string(i) + " camera " +
                       std::to_string(c));
          EXPECT_EQ(x.visible, y.visible);
          EXPECT_EQ(x.px, y.px);
          EXPECT_EQ(x.area_px, y.area_px);
          EXPECT_EQ(x.radius_px, y.radius_px);
          EXPECT_EQ(x.why, y.why);
          ++sightings;
          seen += y.visible;
        }
      std::array<Image, 2> ia, ib;
      ASSERT_TRUE(boxes.last_images(ia) && whole.last_images(ib));
      for (int c = 0; c < 2; ++c) EXPECT_TRUE(ia[c].bgr == ib[c].bgr) << "camera " << c;
    }
  }
  // most markers are in view, some are not: both cases were compared
  EXPECT_GT(seen, sightings / 2);
  EXPECT_LT(seen, sightings);
}

}  // namespace
}  // namespace calfree
