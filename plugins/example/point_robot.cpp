// example_point: the template for plugin authors. A point "arm" whose tip follows each command,
// with optional Gaussian noise, inside a box. Copy this folder, rename the class and the plugin
// name, and replace the bodies with calls to your hardware or simulator.
//
// Config keys (`robot: {plugin: example_point, ...}`):
//   home_mm   [x, y, z] mm, default [450, 0, 600]: tip position at home
//   noise_mm  mm, default 0: standard deviation of the noise added to every move
//   seed      default 1: seed of that noise
//   box_mm    mm, default 800: half-size of the cube around home the tip may move in; above
//             noise_mm (validate)
#include <calfree/plugin.hpp>

#include <optional>
#include <random>

namespace example {

class PointRobot final : public calfree::Robot {
 public:
  // The keys this plugin accepts; the engine validates the config against them.
  static calfree::Schema schema() {
    namespace param = calfree::param;
    return {
        param::vec3("home_mm", {450, 0, 600}, "mm", "tip position at home"),
        param::number("noise_mm", 0, "mm", "std. deviation of noise added to every move", 0, 50),
        param::integer("seed", 1, "", "seed of the noise"),
        param::number("box_mm", 800, "mm", "half-size of the cube around home the tip stays in", 1,
                      1e5),
    };
  }

  // Checks across keys, which the schema's ranges cannot state. `calfree check` runs it without
  // making the robot, the factory before the constructor; it must open and move nothing.
  static void validate(const calfree::Params& p) {
    if (p.number("noise_mm") >= p.number("box_mm")) p.fail("noise_mm", "must be below box_mm");
  }

  explicit PointRobot(const calfree::Params& p)
      : home_(p.vec3("home_mm")),
        noise_(p.number("noise_mm")),
        box_(p.number("box_mm")),
        rng_(static_cast<std::uint64_t>(p.integer("seed"))),
        tip_(home_) {}

  calfree::RobotState do_state() override {
    calfree::RobotState s;
    s.tip_mm = tip_;
    s.time_s = time_;
    return s;
  }

  void do_advance(double dt_s) override {
    time_ += dt_s;
    tip_ = goal_.value_or(tip_);  // a point has no dynamics: it is there at once
  }

  calfree::MoveResult do_home() override {
    tip_ = home_;
    goal_.reset();
    return {calfree::MoveStatus::Reached, tip_, home_, 0, ""};
  }

  void do_stop() override { goal_.reset(); }

 protected:
  calfree::MoveResult do_move_by(const calfree::Vec3& delta_mm) override {
    calfree::MoveResult r;
    r.commanded_mm = clamp(tip_ + delta_mm);
    r.status = r.commanded_mm == tip_ + delta_mm ? calfree::MoveStatus::Reached
                                                 : calfree::MoveStatus::Clamped;
    std::normal_distribution<double> n(0.0, noise_ > 0 ? noise_ : 1.0);
    calfree::Vec3 noise = calfree::Vec3::Zero();
    if (noise_ > 0)
      for (int i = 0; i < 3; ++i) noise[i] = n(rng_);
    tip_ = clamp(r.commanded_mm + noise);
    r.tip_mm = tip_;
    return r;
  }

  void do_set_goal(const calfree::Vec3& tip_mm) override { goal_ = clamp(tip_mm); }

 private:
  calfree::Vec3 clamp(const calfree::Vec3& p) const {
    const calfree::Vec3 half = calfree::Vec3::Constant(box_);
    return p.cwiseMax(home_ - half).cwiseMin(home_ + half);
  }

  calfree::Vec3 home_;
  double noise_, box_;
  std::mt19937_64 rng_;
  calfree::Vec3 tip_;
  std::optional<calfree::Vec3> goal_;
  double time_ = 0;
};

}  // namespace example

CALFREE_REGISTER_ROBOT(example::PointRobot, "example_point", "1.0.0",
                       "example out-of-tree plugin: a point tip that follows commands")
