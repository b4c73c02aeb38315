// faulty_robot: a point robot with a simulated scene (like mock) that misbehaves on purpose at
// chosen moves, for the tests of what the engine does with a plugin that fails mid-episode.
// Test-only (NO_INSTALL).
//
// Moves are counted over the robot's life (every move_by and set_goal, all episodes): moves
// fail_at_move, fail_at_move + fail_every, ... misbehave as `failure` says:
//   throw    the call throws std::runtime_error (a simulated plugin's bug): that episode fails
//   backend  the call throws BackendError, and so does every later one but stop() (the device
//            is gone): the job stops
//   nan      the robot reports a NaN tip position from then until the next home
//   construct  the factory itself throws (a plugin that cannot start: missing device, model)
// goal_delay_s: a streamed goal is followed only after this much robot time (a device's dead
// time), reporting `moving` meanwhile; a healthy behaviour, for the conformance check.
#include <calfree/plugin.hpp>
#include <calfree/scene.hpp>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace calfree {
namespace {

class FaultyRobot final : public Robot, public SimScene {
 public:
  static Schema schema() {
    return {
        param::vec3("home_mm", {450, 0, 600}, "mm", "tip position at home, base frame"),
        param::vec3("target_mm", {700, 0, 600}, "mm", "initial position of the target ball"),
        param::integer("fail_at_move", 0, "", "first move that misbehaves (0: none)", 0),
        param::integer("fail_every", 0, "", "then every this many moves (0: only once)", 0),
        param::text("failure", "throw", "how a move misbehaves",
                    {"throw", "backend", "nan", "construct"}),
        param::number("goal_delay_s", 0, "s", "dead time before a streamed goal is followed", 0),
    };
  }

  explicit FaultyRobot(const Params& p)
      : home_(p.vec3("home_mm")),
        target_(p.vec3("target_mm")),
        fail_at_(p.integer("fail_at_move")),
        every_(p.integer("fail_every")),
        failure_(p.text("failure")),
        goal_delay_s_(p.number("goal_delay_s")) {
    if (failure_ == "construct") throw std::runtime_error("faulty_robot: cannot start (injected)");
    tip_ = goal_ = home_;
  }

  RobotState do_state() override {
    gone_check();
    RobotState s;
    s.tip_mm = tip_;
    s.joints = {tip_.x(), tip_.y(), tip_.z()};
    s.moving = tip_.allFinite() && (goal_ - tip_).norm() > 1e-9;  // travelling to a streamed goal
    s.time_s = time_;
    return s;
  }
  void do_advance(double dt_s) override {
    gone_check();
    if (dt_s <= 0) return;
    time_ += dt_s;
    const double moving_s = std::min(dt_s, time_ - goal_from_s_);
    if (moving_s <= 0) return;  // the dead time after the goal
    const Vec3 d = goal_ - tip_;
    const double step = 500 * moving_s;
    if (tip_.allFinite()) tip_ = d.norm() <= step ? goal_ : Vec3(tip_ + d.normalized() * step);
  }
  MoveResult do_home() override {
    gone_check();
    tip_ = goal_ = home_;
    time_ += 0.5;
    return {MoveStatus::Reached, tip_, home_, 0, ""};
  }
  void do_stop() override { goal_ = tip_; }  // safe at any time, even once the device is gone
  SimScene* scene() override { return this; }

  // SimScene: the white tip marker and the red ball
  std::vector<VisualShape> shapes() const override {
    VisualShape marker;
    marker.kind = VisualShape::Kind::Sphere;
    marker.size = Vec3::Constant(10);
    marker.pose = Pose(Eigen::Translation3d(home_or_tip()));
    marker.rgb = {1, 1, 1};
    marker.role = "tip_marker";
    VisualShape ball = marker;
    ball.size = Vec3::Constant(20);
    ball.pose = Pose(Eigen::Translation3d(target_));
    ball.rgb = {0.9f, 0.05f, 0.05f};
    ball.role = "target";
    return {marker, ball};
  }
  Pose mount_pose() const override { return Pose(Eigen::Translation3d(home_or_tip())); }
  Vec3 tip_marker() const override { return home_or_tip(); }
  Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return 20; }
  void set_target(const Vec3& p) override { target_ = p; }

 protected:
  MoveResult do_move_by(const Vec3& delta_mm) override {
    if (command(tip_ + delta_mm)) tip_ = goal_;
    time_ += 0.5;
    return {MoveStatus::Reached, tip_, tip_, 0, ""};
  }
  void do_set_goal(const Vec3& tip_mm) override {
    if (command(tip_mm)) goal_from_s_ = time_ + goal_delay_s_;
  }

 private:
  // One motion command (a move goes at once, a goal is followed as time advances), misbehaving
  // where the config says.
  bool command(const Vec3& goal) {
    gone_check();
    ++moves_;
    const bool bad = fail_at_ > 0 && moves_ >= fail_at_ &&
                     (moves_ == fail_at_ || (every_ > 0 && (moves_ - fail_at_) % every_ == 0));
    const std::string where = "move " + std::to_string(moves_);
    if (bad && failure_ == "throw")
      throw std::runtime_error("faulty_robot: " + where + " failed (injected)");
    if (bad && failure_ == "backend") {
      gone_ = true;
      throw BackendError("faulty_robot: device gone at " + where + " (injected)");
    }
    if (bad || !tip_.allFinite()) {  // nan, and it stays so until home
      tip_ = goal_ = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
      return false;
    }
    goal_ = goal;
    return true;
  }
  void gone_check() const {
    if (gone_) throw BackendError("faulty_robot: the device is gone");
  }
  // the scene still draws the arm where it really is (the NaN is only what the robot reports)
  Vec3 home_or_tip() const { return tip_.allFinite() ? tip_ : home_; }

  Vec3 home_, target_;
  std::int64_t fail_at_, every_;
  std::string failure_;
  double goal_delay_s_;
  Vec3 tip_, goal_;
  double time_ = 0;
  double goal_from_s_ = 0;  // robot time from which the streamed goal is followed
  std::int64_t moves_ = 0;
  bool gone_ = false;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_ROBOT(calfree::FaultyRobot, "faulty_robot", "0.1.0",
                       "test-only point robot that throws or reports NaN at chosen moves")
