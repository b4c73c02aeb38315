// example_scene: the template for a simulated robot that calfree's simulated cameras can see.
// A 3-axis gantry: its tip (a point) moves straight to each command inside a box, and it offers
// a SimScene (calfree/scene.hpp), so the `projected` and `rendered` vision backends work on it
// and pretraining can place the target ball. Copy this folder, rename the class and the plugin
// name, and replace the motion with your simulator's.
//
// The scene contract it keeps (calfree/scene.hpp, docs/plugin-guide.md "Simulated scene"):
// a white sphere of role "tip_marker" at the tip, a red sphere of role "target" where the ball
// was put, and a camera mount frame whose origin is the tip and whose axes are the base frame's
// (a gantry never turns its tool), so the config's `cameras` see the tip and, from home, the
// `targets` box.
//
// Config keys (`robot: {plugin: example_scene, ...}`): the members of SceneParameters below.
#include <calfree/plugin.hpp>
#include <calfree/scene.hpp>

#include <string>
#include <vector>

namespace example {

// One member per config key, its initializer the default; fields() gives each key its name,
// unit, doc and range once, and both the schema and the loading come from it (params.hpp).
struct SceneParameters {
  calfree::Vec3 home_mm{450, 0, 600};
  calfree::Vec3 travel_min_mm{200, -500, 200};
  calfree::Vec3 travel_max_mm{1000, 500, 1000};
  double speed_mm_s = 500;
  double marker_radius_mm = 10;
  double target_radius_mm = 20;

  static calfree::Fields<SceneParameters> fields() {
    using P = SceneParameters;
    using namespace calfree::param;
    return {
        field("home_mm", &P::home_mm, "mm", "tip position at home"),
        // a dotted key is a nested map in YAML: `travel: {min_mm: [...], max_mm: [...]}`
        field("travel.min_mm", &P::travel_min_mm, "mm", "lower end of each axis' travel"),
        field("travel.max_mm", &P::travel_max_mm, "mm", "upper end of each axis' travel"),
        field("speed_mm_s", &P::speed_mm_s, "mm/s", "tip speed toward a streamed goal", 1, 1e5),
        field("marker_radius_mm", &P::marker_radius_mm, "mm", "radius of the white tip marker", 1,
              100),
        field("target_radius_mm", &P::target_radius_mm, "mm", "radius of the red target ball", 1,
              200),
    };
  }
};

class SceneRobot final : public calfree::Robot, public calfree::SimScene {
 public:
  using Parameters = SceneParameters;  // the registration macro derives the schema from it

  // Well-typed but unusable values, checked before the constructor runs (and by calfree check):
  // one line naming the file, the line and the key.
  static void validate(const calfree::Params& p) {
    const auto c = calfree::load<Parameters>(p);
    if ((c.travel_min_mm.array() >= c.travel_max_mm.array()).any())
      p.fail("travel.max_mm", "must be above travel.min_mm on every axis");
    if (clamp(c, c.home_mm) != c.home_mm) p.fail("home_mm", "lies outside the axes' travel");
  }

  explicit SceneRobot(const calfree::Params& p)
      : cfg_(calfree::load<Parameters>(p)),
        tip_(cfg_.home_mm),
        goal_(cfg_.home_mm),
        // somewhere in front of the tip until the engine places it
        target_(cfg_.home_mm + calfree::Vec3(300, 0, 0)) {}

  // Robot

  calfree::SimScene* scene() override { return this; }

  // SimScene: what the simulated cameras draw (rendered) or project (projected)
  std::vector<calfree::VisualShape> shapes() const override {
    using calfree::VisualShape;
    auto shape = [](VisualShape::Kind kind, const calfree::Vec3& size, const calfree::Pose& pose,
                    const Eigen::Vector3f& rgb, std::string role) {
      VisualShape s;
      s.kind = kind;
      s.size = size;
      s.pose = pose;
      s.rgb = rgb;
      s.role = std::move(role);
      return s;
    };
    const auto at = [](const calfree::Vec3& p) { return calfree::Pose(Eigen::Translation3d(p)); };
    // the tool: a grey rod from the carriage 100 mm behind the tip (cylinders lie along their
    // local z, turned here onto x); neither white nor red, so the detector never takes it for a
    // marker
    const calfree::Pose rod = at(tip_ - calfree::Vec3(50 + cfg_.marker_radius_mm / 2, 0, 0)) *
                              Eigen::AngleAxisd(EIGEN_PI / 2, calfree::Vec3::UnitY());
    return {
        shape(VisualShape::Kind::Cylinder, {4, 4, 100 - cfg_.marker_radius_mm}, rod,
              {0.3f, 0.3f, 0.3f}, "tool"),
        shape(VisualShape::Kind::Sphere, calfree::Vec3::Constant(cfg_.marker_radius_mm), at(tip_),
              {1, 1, 1}, "tip_marker"),
        shape(VisualShape::Kind::Sphere, calfree::Vec3::Constant(cfg_.target_radius_mm),
              at(target_), {0.9f, 0.05f, 0.05f}, "target"),
    };
  }
  calfree::Pose mount_pose() const override { return calfree::Pose(Eigen::Translation3d(tip_)); }
  calfree::Vec3 tip_marker() const override { return tip_; }
  calfree::Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return cfg_.target_radius_mm; }
  void set_target(const calfree::Vec3& position_mm) override { target_ = position_mm; }

 protected:
  // What the interface's public methods call after checking their arguments (robot.hpp): the
  // engine calls state(), move_by(), ..., never these.
  calfree::RobotState do_state() override {
    calfree::RobotState s;
    s.tip_mm = tip_;
    s.joints = {tip_.x(), tip_.y(), tip_.z()};  // the gantry's three axes, mm
    s.moving = tip_ != goal_;
    s.time_s = time_;
    return s;
  }

  void do_advance(double dt_s) override {
    if (!(dt_s > 0)) return;
    time_ += dt_s;
    const calfree::Vec3 d = goal_ - tip_;
    const double step = cfg_.speed_mm_s * dt_s;
    tip_ = d.norm() <= step ? goal_ : calfree::Vec3(tip_ + d.normalized() * step);
  }

  calfree::MoveResult do_home() override {
    tip_ = goal_ = cfg_.home_mm;  // the same state every time: episodes do not depend on order
    return {calfree::MoveStatus::Reached, tip_, cfg_.home_mm, 0, ""};
  }

  void do_stop() override { goal_ = tip_; }

  // each axis drives to its end of travel at most: a move past it is cut there (clamped)
  calfree::MoveResult do_move_by(const calfree::Vec3& delta_mm) override {
    const calfree::Vec3 wanted = tip_ + delta_mm;
    tip_ = goal_ = clamp(wanted);
    const bool cut = tip_ != wanted;
    return {cut ? calfree::MoveStatus::Clamped : calfree::MoveStatus::Reached, tip_, tip_, 0,
            cut ? "an axis reached the end of its travel" : ""};
  }

  void do_set_goal(const calfree::Vec3& tip_mm) override { goal_ = clamp(tip_mm); }

 private:
  static calfree::Vec3 clamp(const SceneParameters& c, const calfree::Vec3& p) {
    return p.cwiseMax(c.travel_min_mm).cwiseMin(c.travel_max_mm);
  }
  calfree::Vec3 clamp(const calfree::Vec3& p) const { return clamp(cfg_, p); }

  SceneParameters cfg_;
  calfree::Vec3 tip_, goal_, target_;
  double time_ = 0;
};

}  // namespace example

CALFREE_REGISTER_ROBOT(example::SceneRobot, "example_scene", "1.0.0",
                       "example out-of-tree simulated robot: a gantry tip with a scene for the "
                       "simulated cameras")
