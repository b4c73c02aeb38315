// The projected backend: errors, exact positions, visibility (out of view, occluded), time.
#include <gtest/gtest.h>
#include <calfree/vision/geometry.hpp>

#include <cmath>
#include <numbers>

#include "projected_vision.hpp"
#include "support.hpp"

namespace calfree {
namespace {

Params defaults(std::map<std::string, ParamValue> o = {}) {
  return test::make_params(calfree::schema_of<ProjectedVision::Parameters>(), "vision", o);
}

TEST(Projected, NeedsASimulatedRobot) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  try {
    ProjectedVision dut(defaults(), {rig, robot});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "vision 'projected' needs a simulated robot; this robot has no scene");
  }
}

// The centre of a sphere's silhouette by brute force, independent of the backend's ellipse
// formula (vision::project_sphere): the bounding box of the projections of 720 x 360 points on
// the sphere, whose centre is the centre of the elliptic outline.
Vec2 silhouette_centre(const CameraModel& camera, const Pose& mount, const Vec3& c, double r) {
  Vec2 lo = Vec2::Constant(1e18), hi = Vec2::Constant(-1e18);
  for (int i = 0; i < 720; ++i)
    for (int j = 0; j <= 360; ++j) {
      const double az = i * std::numbers::pi / 360, el = (j - 180) * std::numbers::pi / 360;
      const Vec3 p =
          c + r * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const auto px = camera.project(mount, p);
      if (!px) continue;
      lo = lo.cwiseMin(*px);
      hi = hi.cwiseMax(*px);
    }
  return (lo + hi) / 2;
}

TEST(Projected, PositionsAreSilhouetteCentres) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  robot.advance(4.5);
  const CameraRig rig = test::standard_rig();
  ProjectedVision dut(defaults(), {rig, robot});
  const Observation obs = dut.observe();
  ASSERT_TRUE(obs.complete());
  EXPECT_DOUBLE_EQ(obs.time_s, 4.5);
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = rig.cameras[c];
    const Vec2 tip =
        silhouette_centre(cam, robot.mount_pose(), robot.tip_marker(), robot.marker_radius);
    const Vec2 target =
        silhouette_centre(cam, robot.mount_pose(), robot.target(), robot.target_radius);
    EXPECT_LT((obs.cameras[c].tip.px - tip).norm(), 0.02) << "camera " << c;
    EXPECT_LT((obs.cameras[c].target.px - target).norm(), 0.02) << "camera " << c;
    // the ball off the optical axis: its silhouette centre is not where its centre projects
    EXPECT_GT((target - *cam.project(robot.mount_pose(), robot.target())).norm(), 0.05);
    EXPECT_EQ(obs.cameras[c].target.area_px, 0);
  }
  // the tip marker rides with the cameras: it stays put in the images when the arm moves
  robot.set_tip({500, 50, 650});
  const Observation moved = dut.observe();
  EXPECT_NEAR((moved.cameras[0].tip.px - obs.cameras[0].tip.px).norm(), 0, 1e-9);
  EXPECT_GT((moved.cameras[0].target.px - obs.cameras[0].target.px).norm(), 5);
}

TEST(Projected, OutOfViewAndBehindTheCameraAreNotVisible) {
  test::SceneRobot robot({450, 0, 600}, {450, 0, 300});
  const CameraRig rig = test::standard_rig();
  ProjectedVision dut(defaults(), {rig, robot});
  EXPECT_FALSE(dut.observe().cameras[0].target.visible);
  robot.set_target({100, 0, 650});  // behind the cameras
  EXPECT_FALSE(dut.observe().cameras[1].target.visible);
  // a ball the border cuts is seen while its silhouette's centre is in the image (as the
  // rendered cameras' detector sees it, by its sphere fit), and not once the centre is past it
  const CameraModel& a = rig.cameras[0];
  bool cut_seen = false;
  for (double z = 600; z < 2000; z += 5) {
    robot.set_target({700, 0, z});
    const auto s = vision::project_sphere(a, robot.mount_pose(), robot.target(), 20);
    if (!s || s->min.y() >= 0) continue;
    const MarkerSighting seen = dut.observe().cameras[0].target;
    if (s->centre.y() > 0) {
      ASSERT_TRUE(seen.visible) << z << ": " << seen.why;
      EXPECT_LT((seen.px - s->centre).norm(), 1e-9);
      EXPECT_NEAR(seen.radius_px, std::sqrt(s->area_px / M_PI), 1e-9);
      cut_seen = true;
    } else {
      EXPECT_FALSE(seen.visible) << z;
      EXPECT_EQ(seen.why.rfind("out of the image, past the top edge", 0), 0u) << seen.why;
      EXPECT_TRUE(cut_seen) << "no pose found with the ball's centre just inside the top border";
      return;
    }
  }
  FAIL() << "no pose found with the ball's centre past the top border";
}

TEST(Projected, OccludedMarkersAreNotVisibleUnlessOcclusionIsOff) {
  test::SceneRobot robot({450, 0, 600}, {800, 0, 600});
  robot.extra.push_back(test::box({650, 0, 600}, {10, 800, 800}, {0.5f, 0.5f, 0.5f}));
  const CameraRig rig = test::standard_rig();
  ProjectedVision dut(defaults(), {rig, robot});
  const Observation obs = dut.observe();
  EXPECT_TRUE(obs.cameras[0].tip.visible) << "the tool rod hides only part of the tip marker";
  EXPECT_FALSE(obs.cameras[0].target.visible);
  EXPECT_FALSE(obs.cameras[1].target.visible);
  ProjectedVision see_through(defaults({{"occlusion", false}}), {rig, robot});
  EXPECT_TRUE(see_through.observe().complete());
}

}  // namespace
}  // namespace calfree
