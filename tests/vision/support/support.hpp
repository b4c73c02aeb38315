// Test support for the vision tests: parameters from a schema, a small simulated robot with its
// own scene, a robot without a scene, camera rigs, and the rendered/projected agreement check.
#pragma once

#include <calfree/params.hpp>
#include <calfree/robot.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision.hpp>

#include <map>
#include <string>
#include <vector>

namespace calfree::test {

// A Params for `schema` holding every default, with `overrides` on top (where "test").
Params make_params(const Schema& schema, const std::string& section,
                   const std::map<std::string, ParamValue>& overrides = {});

// Two 320 x 240 cameras, 60 deg vertical FOV, behind and beside the tip (left and right),
// looking forward past it, as on the PA-10 tool. `spread` (0..1) jitters nothing at 0.
CameraRig standard_rig();
// A rig with camera mounts drawn at random around the standard ones (for the cross-check).
CameraRig random_rig(Rng& rng);

// A point robot whose tool is like the PA-10's (a plate 110 mm behind the tip, a rod out to the
// white marker sphere) and a red target ball, plus any `extra` shapes (distractors, links).
class SceneRobot : public Robot, public SimScene {
 public:
  explicit SceneRobot(Vec3 tip = {450, 0, 600}, Vec3 target = {700, 0, 600});
  RobotState do_state() override;
  void do_advance(double dt_s) override { time_ += dt_s; }
  MoveResult do_home() override;
  void do_stop() override {}
  SimScene* scene() override { return this; }

  std::vector<VisualShape> shapes() const override;
  Pose mount_pose() const override { return Pose(Eigen::Translation3d(tip_)); }
  Vec3 tip_marker() const override { return tip_; }
  Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return target_radius; }
  void set_target(const Vec3& p) override { target_ = p; }

  void set_tip(const Vec3& p) { tip_ = p; }
  double marker_radius = 10;
  double target_radius = 20;
  std::vector<VisualShape> extra;  // world poses

 protected:
  MoveResult do_move_by(const Vec3& d) override;
  void do_set_goal(const Vec3& p) override { tip_ = p; }

 private:
  Vec3 tip_, target_;
  double time_ = 0;
};

// Hardware-like: no scene.
class NoSceneRobot : public Robot {
 public:
  RobotState do_state() override { return {}; }
  void do_advance(double) override {}
  MoveResult do_home() override { return {}; }
  void do_stop() override {}

 protected:
  MoveResult do_move_by(const Vec3&) override { return {}; }
  void do_set_goal(const Vec3&) override {}
};

VisualShape sphere(const Vec3& centre, double radius, Eigen::Vector3f rgb, std::string role = "");
VisualShape box(const Vec3& centre, const Vec3& size, Eigen::Vector3f rgb, std::string role = "");

// True when the marker with role `role` is wholly in view of camera `cam`: its silhouette lies
// inside the image (1 px margin) and nothing hides any of its outline (32 points, 0.99 of the
// way out) but the shapes listed by role in `allowed` (the tool rod in front of the tip marker).
bool fully_in_view(const SimScene& scene, const CameraModel& cam, const std::string& role,
                   const std::vector<std::string>& allowed = {});

// The rendered-vs-projected cross-check over one pose of a scene: observes with both backends
// and, where both markers are fully in view of both cameras (fully_in_view; the tool rod may
// cover part of the tip marker), records the largest pixel difference.
struct Agreement {
  int samples = 0;          // poses checked
  int compared = 0;         // poses with both markers fully in view of both cameras
  int rendered_missed = 0;  // compared poses where rendered did not see a marker
  double max_tip_px = 0, max_target_px = 0;
  double sum_tip_px = 0, sum_target_px = 0;
};
void compare_once(Vision& rendered, Vision& projected, const SimScene& scene, const CameraRig& rig,
                  Agreement& a);

}  // namespace calfree::test
