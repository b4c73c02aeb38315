// mock: a point robot with a simulated scene, beside the real backends (ros2_control's habit).
//
// The tip is a point that moves exactly (or with Gaussian noise) by each command, inside a
// workspace box; streamed goals are followed at a bounded speed as time advances. It has a
// SimScene (tip marker, tool plate, target ball, camera mount at the tip with the base frame's
// axes), so the projected and rendered vision backends work on it: fast, exact tests of learners
// without Bullet. Plugin authors: this file is the smallest complete robot backend to read.
#include <calfree/plugin.hpp>
#include <calfree/scene.hpp>

#include <algorithm>
#include <cmath>
#include <random>

namespace calfree {
namespace {

bool in_box(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
}

// Config keys of `robot: {plugin: mock, ...}`: one member each, its initializer the default.
struct MockParameters {
  Vec3 home_mm{450, 0, 600};
  Vec3 workspace_min_mm{0, -600, 100};
  Vec3 workspace_max_mm{1100, 600, 1200};
  double noise_mm = 0;
  std::uint64_t seed = 1;
  double speed_mm_s = 500;
  double move_time_s = 0.5;
  Vec3 target_mm{700, 0, 600};
  double target_radius_mm = 20;
  double marker_radius_mm = 10;
  static Fields<MockParameters> fields() {
    using P = MockParameters;
    using namespace param;
    return {
        field("home_mm", &P::home_mm, "mm", "tip position at home, base frame"),
        field("workspace.min_mm", &P::workspace_min_mm, "mm", "lower corner of the tip box"),
        field("workspace.max_mm", &P::workspace_max_mm, "mm", "upper corner of the tip box"),
        field("noise_mm", &P::noise_mm, "mm", "std. deviation of Gaussian noise on each move", 0,
              100),
        field("seed", &P::seed, "", "seed of the move noise", 0, 9e15),
        field("speed_mm_s", &P::speed_mm_s, "mm/s", "tip speed toward a streamed goal", 1, 1e5),
        field("move_time_s", &P::move_time_s, "s", "robot time one move_by takes", 0, 100),
        field("target_mm", &P::target_mm, "mm", "initial position of the target ball"),
        field("target_radius_mm", &P::target_radius_mm, "mm", "radius of the red target ball", 1,
              500),
        field("marker_radius_mm", &P::marker_radius_mm, "mm", "radius of the white tip marker", 1,
              500),
    };
  }
};

class MockRobot final : public Robot, public SimScene {
 public:
  using Parameters = MockParameters;

  // What the schema cannot say: the box's corners in order, home inside it.
  static void validate(const Params& p) {
    const auto c = load<Parameters>(p);
    if ((c.workspace_min_mm.array() >= c.workspace_max_mm.array()).any())
      p.fail("workspace.max_mm", "must be above workspace.min_mm on every axis");
    if (!in_box(c.home_mm, c.workspace_min_mm, c.workspace_max_mm))
      p.fail("home_mm", "lies outside the workspace box");
  }

  explicit MockRobot(const Params& p)
      : cfg_(load<Parameters>(p)),
        rng_(cfg_.seed),
        target_(cfg_.target_mm),
        tip_(cfg_.home_mm),
        goal_(cfg_.home_mm) {}

  RobotState do_state() override {
    RobotState s;
    s.tip_mm = tip_;
    s.joints = {tip_.x(), tip_.y(), tip_.z()};
    s.moving = (goal_ - tip_).norm() > 1e-9;
    s.time_s = time_;
    return s;
  }

  void do_advance(double dt_s) override {
    if (dt_s <= 0) return;
    time_ += dt_s;
    const Vec3 d = goal_ - tip_;
    const double step = cfg_.speed_mm_s * dt_s;
    tip_ = d.norm() <= step ? goal_ : Vec3(tip_ + d.normalized() * step);
  }

  MoveResult do_home() override {
    tip_ = goal_ = cfg_.home_mm;
    time_ += cfg_.move_time_s;
    return {MoveStatus::Reached, tip_, cfg_.home_mm, 0, ""};
  }

  void do_stop() override { goal_ = tip_; }

  SimScene* scene() override { return this; }

  // SimScene
  std::vector<VisualShape> shapes() const override {
    std::vector<VisualShape> out;
    // the tool as on the PA-10: a plate 110 mm behind the tip and a rod out to the marker, so
    // cameras mounted behind and beside the tip see the marker past the plate
    VisualShape plate;
    plate.kind = VisualShape::Kind::Box;
    plate.size = Vec3(10, 60, 60);
    plate.pose = Pose(Eigen::Translation3d(tip_ - Vec3(110, 0, 0)));
    plate.rgb = {0.35f, 0.35f, 0.4f};
    plate.role = "tool";
    out.push_back(plate);
    VisualShape rod;
    rod.kind = VisualShape::Kind::Cylinder;
    rod.size = Vec3(6, 6, 100);
    rod.pose = Pose(Eigen::Translation3d(tip_ - Vec3(55, 0, 0)) *
                    Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
    rod.rgb = {0.3f, 0.3f, 0.3f};
    rod.role = "tool";
    out.push_back(rod);
    VisualShape marker;
    marker.kind = VisualShape::Kind::Sphere;
    marker.size = Vec3::Constant(cfg_.marker_radius_mm);
    marker.pose = Pose(Eigen::Translation3d(tip_));
    marker.rgb = {1, 1, 1};
    marker.role = "tip_marker";
    out.push_back(marker);
    VisualShape ball;
    ball.kind = VisualShape::Kind::Sphere;
    ball.size = Vec3::Constant(cfg_.target_radius_mm);
    ball.pose = Pose(Eigen::Translation3d(target_));
    ball.rgb = {0.9f, 0.05f, 0.05f};
    ball.role = "target";
    out.push_back(ball);
    return out;
  }
  Pose mount_pose() const override { return Pose(Eigen::Translation3d(tip_)); }
  Vec3 tip_marker() const override { return tip_; }
  Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return cfg_.target_radius_mm; }
  void set_target(const Vec3& p) override { target_ = p; }

 protected:
  MoveResult do_move_by(const Vec3& delta_mm) override {
    const Vec3 wanted = tip_ + delta_mm;
    const Vec3 goal = clamp(wanted);
    MoveResult r;
    r.status = (goal - wanted).norm() > 1e-9 ? MoveStatus::Clamped : MoveStatus::Reached;
    r.commanded_mm = goal;
    std::normal_distribution<double> n(0.0, 1.0);
    Vec3 noise = Vec3::Zero();
    if (cfg_.noise_mm > 0)
      for (int i = 0; i < 3; ++i) noise[i] = n(rng_) * cfg_.noise_mm;  // drawn in a fixed order
    tip_ = goal_ = clamp(goal + noise);
    time_ += cfg_.move_time_s;
    r.tip_mm = tip_;
    if (r.status == MoveStatus::Clamped) r.message = "move left the workspace box; clamped";
    return r;
  }
  void do_set_goal(const Vec3& tip_mm) override { goal_ = clamp(tip_mm); }

 private:
  Vec3 clamp(const Vec3& p) const {
    return p.cwiseMax(cfg_.workspace_min_mm).cwiseMin(cfg_.workspace_max_mm);
  }

  Parameters cfg_;
  std::mt19937_64 rng_;
  Vec3 target_;
  Vec3 tip_, goal_;
  double time_ = 0;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_ROBOT(calfree::MockRobot, "mock", "1.0.0",
                       "point robot with a simulated scene, for tests and as a reading example")
