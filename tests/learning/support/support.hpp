// Test support for tests/learning (and the figures program in bench/learning): parameters from a
// schema, plugin loading through dlopen, an analytic point robot and vision (J is a known
// function of the tip position), and the camera rig of the learner tests.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/params.hpp>
#include <calfree/plugin.hpp>
#include <calfree/robot.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>

namespace calfree::test {

// Params of `section` holding every schema key: the default, or the override.
Params params_from(const Schema& schema, const std::string& section,
                   const std::map<std::string, ParamValue>& overrides = {});

// Loads build/lib/calfree/plugins/calfree-<name>.so and returns its checked manifest. The
// library stays loaded for the life of the process.
const PluginManifest& load_plugin(const std::string& name);
std::unique_ptr<Robot> make_robot(const std::string& plugin,
                                  const std::map<std::string, ParamValue>& overrides = {});
// A vision plugin for `context` (e.g. "projected" on the mock robot's scene).
std::unique_ptr<Vision> make_vision(const std::string& plugin, const VisionContext& context,
                                    const std::map<std::string, ParamValue>& overrides = {});
std::unique_ptr<Learner> make_learner(const std::string& plugin,
                                      const std::map<std::string, ParamValue>& overrides = {});

// A point whose tip moves exactly by each command. Counts commands.
class PointRobot final : public Robot {
 public:
  explicit PointRobot(Vec3 tip = Vec3::Zero()) : tip_(tip) {}
  RobotState do_state() override;
  void do_advance(double) override {}
  MoveResult do_home() override { return {}; }
  void do_stop() override {}
  std::vector<Vec3> commands;

 protected:
  MoveResult do_move_by(const Vec3& d) override;
  void do_set_goal(const Vec3& p) override { tip_ = p; }

 private:
  Vec3 tip_;
};

// Camera A sees the target at tip_px + fa(tip), camera B at tip_px + fb(tip), so
// J = |fa(tip)| + |fb(tip)|. `visible(tip)` false hides the target from camera A. Ideal cameras
// of a 10^6 px square image with the tip at its centre (analytic_rig()), so no offset the tests
// use leaves the image; keys and J depend on the offsets only.
class AnalyticVision final : public Vision {
 public:
  using Offset = std::function<Vec2(const Vec3&)>;
  AnalyticVision(Robot& robot, Offset fa, Offset fb,
                 std::function<bool(const Vec3&)> visible = nullptr)
      : Vision(analytic_rig()),
        robot_(robot),
        fa_(std::move(fa)),
        fb_(std::move(fb)),
        visible_(std::move(visible)) {}
  static CameraRig analytic_rig();

 protected:
  Observation do_observe() override;

 private:
  Robot& robot_;
  Offset fa_, fb_;
  std::function<bool(const Vec3&)> visible_;
};

// The camera rig of the learner tests: A at (-150, 100, 80) mm and B at (-150, -100, 80) mm in the
// mount frame, both looking at (300, 0, 0); fov 60 deg; 320 x 240; 13 x 20 grid.
CameraRig test_rig();
// A camera at `eye` (mount frame) looking at `at`, image x right, y down, z forward; world up +z.
Pose look_at(const Vec3& eye, const Vec3& at);

}  // namespace calfree::test
