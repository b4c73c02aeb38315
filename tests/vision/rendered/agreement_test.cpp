// The cross-check that proves rendering and detection right: over hundreds of random camera
// mounts, tip positions and targets, `rendered` (OSMesa + detector) agrees with `projected`
// (exact geometry) within 1 px for the tip marker and the target in both cameras, whenever both
// markers are fully in view (the tool rod, always in front of the tip marker for cameras behind
// the tip, is allowed to hide part of it: the detector's sphere fit is made for that).
#include <gtest/gtest.h>

#include "projected_vision.hpp"
#include "rendered_vision.hpp"
#include "support.hpp"

#include <cstdio>
#include <random>

namespace calfree {
namespace {

// Both backends with their default parameters, seeing `robot` through `rig`.
struct Backends {
  Backends(const CameraRig& rig, test::SceneRobot& robot)
      : rendered(test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
                 {rig, robot}),
        projected(test::make_params(calfree::schema_of<ProjectedVision::Parameters>(), "vision"),
                  {rig, robot}) {}
  RenderedVision rendered;
  ProjectedVision projected;
};

TEST(Agreement, RenderedMatchesProjectedWithinOnePixel) {
  Rng rng(episode_seed(2024, 0));
  std::uniform_real_distribution<double> u(-1, 1);
  test::Agreement a;
  constexpr int kRigs = 12, kPosesPerRig = 40;
  for (int r = 0; r < kRigs; ++r) {
    const CameraRig rig = test::random_rig(rng);
    test::SceneRobot robot;
    Backends both(rig, robot);
    for (int i = 0; i < kPosesPerRig; ++i) {
      const Vec3 tip(450 + 200 * u(rng), 150 * u(rng), 600 + 150 * u(rng));
      robot.set_tip(tip);
      robot.set_target(tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
      test::compare_once(both.rendered, both.projected, robot, rig, a);
    }
  }
  RecordProperty("compared", a.compared);
  RecordProperty("max_tip_px", std::to_string(a.max_tip_px));
  RecordProperty("max_target_px", std::to_string(a.max_target_px));
  std::printf(
      "agreement: %d of %d poses fully in view; tip mean %.3f max %.3f px, target mean "
      "%.3f max %.3f px\n",
      a.compared, a.samples, a.sum_tip_px / (2 * a.compared), a.max_tip_px,
      a.sum_target_px / (2 * a.compared), a.max_target_px);
  EXPECT_GE(a.compared, 200);
  EXPECT_EQ(a.rendered_missed, 0);
  EXPECT_LT(a.max_tip_px, 1.0);
  EXPECT_LT(a.max_target_px, 1.0);
}

// With a cluttered scene (grey links near the tool, a second smaller red ball) the detections
// still agree where the markers are fully in view.
TEST(Agreement, HoldsWithDistractors) {
  Rng rng(episode_seed(2024, 1));
  std::uniform_real_distribution<double> u(-1, 1);
  test::Agreement a;
  const CameraRig rig = test::standard_rig();
  test::SceneRobot robot;
  Backends both(rig, robot);
  for (int i = 0; i < 60; ++i) {
    const Vec3 tip(450 + 200 * u(rng), 150 * u(rng), 600 + 150 * u(rng));
    robot.set_tip(tip);
    robot.set_target(tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
    robot.extra = {
        test::box(tip - Vec3(200, 0, 60), {160, 80, 80}, {0.6f, 0.6f, 0.6f}, "link"),
        test::sphere(tip + Vec3(300, 150 * u(rng), -120), 8, {0.9f, 0.05f, 0.05f}, "distractor")};
    test::compare_once(both.rendered, both.projected, robot, rig, a);
  }
  EXPECT_GE(a.compared, 20);
  EXPECT_EQ(a.rendered_missed, 0);
  EXPECT_LT(a.max_tip_px, 1.0);
  EXPECT_LT(a.max_target_px, 1.0);
}

// Where the tip meets the ball, the two backends must agree on what is seen, or pretraining
// (projected) learns goals in a region the deployed cameras (rendered) see otherwise. Tip
// positions on a grid round a target, for the standard cameras and for cameras half as far
// from the tip (tests/rigs/near.yaml); every marker sighting of both cameras compared: 18 of
// 672 differ. With projected's old min_visible 0.5, 56 did (mostly a tip marker partly behind
// the ball, which the detector still finds).
TEST(Agreement, TheySeeTheSameWhereTheTipMeetsTheBall) {
  CameraRig near_rig;
  near_rig.cameras[0].mount = vision::look_at({-75, 50, 40}, {300, 0, 0});
  near_rig.cameras[1].mount = vision::look_at({-75, -50, 40}, {300, 0, 0});
  int sightings = 0, differ = 0;
  for (const CameraRig& rig : {test::standard_rig(), near_rig}) {
    test::SceneRobot robot;
    Backends both(rig, robot);
    const Vec3 target(750, 0, 600);
    robot.set_target(target);
    for (double dz = -30; dz <= 30; dz += 10)
      for (double sx = -10; sx <= 45; sx += 5) {
        robot.set_tip(target - Vec3(sx, 0, dz));
        const Observation r = both.rendered.observe(), p = both.projected.observe();
        for (int c = 0; c < 2; ++c)
          for (const auto m : {&CameraView::tip, &CameraView::target}) {
            ++sightings;
            differ += (r.cameras[c].*m).visible != (p.cameras[c].*m).visible;
          }
      }
  }
  RecordProperty("differ", differ);
  std::printf("agreement round the ball: %d of %d sightings differ\n", differ, sightings);
  EXPECT_LE(differ, sightings / 20) << differ << " of " << sightings;
}

}  // namespace
}  // namespace calfree
