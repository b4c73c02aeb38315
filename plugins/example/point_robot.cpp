// example_point: the template for plugin authors. A point "arm" whose tip follows each command,
// with optional Gaussian noise, inside a box. Copy this folder, rename the class and the plugin
// name, and replace the bodies with calls to your hardware or simulator.
//
// Config keys (`robot: {plugin: example_point, ...}`): the members of PointParameters below.
#include <calfree/plugin.hpp>

#include <cstdint>
#include <optional>
#include <random>

namespace example {

// The plugin's parameters: one member per config key, its initializer the key's default, and
// one fields() line per key with its name, unit, one-line doc and range. That one list is the
// schema (the engine validates the user's section against it, `calfree reference` and
// `calfree plugins --json` print it) and the loading (calfree::load fills the struct), so a key
// cannot be documented, defaulted or read in two different ways.
struct PointParameters {
  calfree::Vec3 home_mm{450, 0, 600};
  double noise_mm = 0;
  std::uint64_t seed = 1;
  double box_mm = 800;

  static calfree::Fields<PointParameters> fields() {
    using P = PointParameters;
    using namespace calfree::param;
    return {
        field("home_mm", &P::home_mm, "mm", "tip position at home"),
        field("noise_mm", &P::noise_mm, "mm", "std. deviation of noise added to every move", 0, 50),
        field("seed", &P::seed, "", "seed of the noise", 0, 9e15),
        field("box_mm", &P::box_mm, "mm", "half-size of the cube around home the tip stays in", 1,
              1e5),
    };
  }
};

class PointRobot final : public calfree::Robot {
 public:
  // The registration macro derives the plugin's schema from this (calfree::schema_of).
  using Parameters = PointParameters;

  // Checks across keys, which the fields' ranges cannot state. `calfree check` runs it without
  // making the robot, the factory before the constructor; it must open and move nothing.
  // p.fail names the file, line and column of the key.
  static void validate(const calfree::Params& p) {
    const auto c = calfree::load<Parameters>(p);
    if (c.noise_mm >= c.box_mm) p.fail("noise_mm", "must be below box_mm");
  }

  // The engine hands over the section validated, defaults filled in; load reads it into the
  // struct.
  explicit PointRobot(const calfree::Params& p)
      : cfg_(calfree::load<Parameters>(p)), rng_(cfg_.seed), tip_(cfg_.home_mm) {}

 protected:
  // What the interface's public methods call after checking their arguments (robot.hpp): the
  // engine calls state(), move_by(), ..., never these.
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
    tip_ = cfg_.home_mm;
    goal_.reset();
    return {calfree::MoveStatus::Reached, tip_, cfg_.home_mm, 0, ""};
  }

  void do_stop() override { goal_.reset(); }

  calfree::MoveResult do_move_by(const calfree::Vec3& delta_mm) override {
    calfree::MoveResult r;
    r.commanded_mm = clamp(tip_ + delta_mm);
    r.status = r.commanded_mm == tip_ + delta_mm ? calfree::MoveStatus::Reached
                                                 : calfree::MoveStatus::Clamped;
    std::normal_distribution<double> n(0.0, cfg_.noise_mm > 0 ? cfg_.noise_mm : 1.0);
    calfree::Vec3 noise = calfree::Vec3::Zero();
    if (cfg_.noise_mm > 0)
      for (int i = 0; i < 3; ++i) noise[i] = n(rng_);
    tip_ = clamp(r.commanded_mm + noise);
    r.tip_mm = tip_;
    return r;
  }

  void do_set_goal(const calfree::Vec3& tip_mm) override { goal_ = clamp(tip_mm); }

 private:
  calfree::Vec3 clamp(const calfree::Vec3& p) const {
    const calfree::Vec3 half = calfree::Vec3::Constant(cfg_.box_mm);
    return p.cwiseMax(cfg_.home_mm - half).cwiseMin(cfg_.home_mm + half);
  }

  PointParameters cfg_;
  std::mt19937_64 rng_;
  calfree::Vec3 tip_;
  std::optional<calfree::Vec3> goal_;
  double time_ = 0;
};

}  // namespace example

CALFREE_REGISTER_ROBOT(example::PointRobot, "example_point", "1.0.0",
                       "example out-of-tree plugin: a point tip that follows commands")
