// One SPSA iteration (the paper's eq. 2-4: a perturbation move, an observation, the update move,
// an observation) through the Environment, with the learners' tuned defaults (c = 7 mm,
// alpha = 200 mm^2/px, updates of at most 30 mm), on
//   BM_SpsaIteration_Pa10: the simulated PA-10 in `dynamics: kinematic` (as pretraining runs it)
//     seen through the projected cameras of configs/sim.yaml: what one iteration of a cold
//     pretraining episode costs;
//   BM_SpsaIteration_IdealArm: an arm whose tip lands exactly where commanded, at no cost: what
//     SPSA, the Environment and the projection cost on their own.
// Every iteration starts at home with the next of 32 targets in the sim.yaml box (untimed).
//   build/bin/learning_spsa_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <calfree/environment.hpp>
#include <calfree/learning/reaching.hpp>
#include <calfree/learning/spsa.hpp>
#include <calfree/vision/geometry.hpp>

#include <benchmark/benchmark.h>

#include <random>

#include "bullet_pa10.hpp"
#include "projected_vision.hpp"

namespace calfree {
namespace {

// The tool of the PA-10 (plate, rod, white marker) and the red ball; moves are exact.
class IdealArm : public Robot, public SimScene {
 public:
  RobotState do_state() override {
    RobotState s;
    s.tip_mm = tip_;
    return s;
  }
  void do_advance(double) override {}
  MoveResult do_home() override {
    tip_ = Vec3(450, 0, 600);
    return reached();
  }
  void do_stop() override {}
  SimScene* scene() override { return this; }
  std::vector<VisualShape> shapes() const override {
    std::vector<VisualShape> out(4);
    out[0].kind = VisualShape::Kind::Box;
    out[0].size = Vec3(10, 60, 60);
    out[0].pose = Pose(Eigen::Translation3d(tip_ - Vec3(110, 0, 0)));
    out[1].kind = VisualShape::Kind::Cylinder;
    out[1].size = Vec3(6, 6, 100);
    out[1].pose = Pose(Eigen::Translation3d(tip_ - Vec3(55, 0, 0)) *
                       Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
    out[2].kind = VisualShape::Kind::Sphere;
    out[2].size = Vec3::Constant(12);
    out[2].pose = Pose(Eigen::Translation3d(tip_));
    out[2].role = "tip_marker";
    out[3].kind = VisualShape::Kind::Sphere;
    out[3].size = Vec3::Constant(20);
    out[3].pose = Pose(Eigen::Translation3d(target_));
    out[3].role = "target";
    return out;
  }
  Pose mount_pose() const override { return Pose(Eigen::Translation3d(tip_)); }
  Vec3 tip_marker() const override { return tip_; }
  Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return 20; }
  void set_target(const Vec3& p) override { target_ = p; }

 protected:
  MoveResult do_move_by(const Vec3& d) override {
    tip_ += d;
    return reached();
  }
  void do_set_goal(const Vec3& p) override { tip_ = p; }

 private:
  MoveResult reached() const {
    MoveResult r;
    r.tip_mm = r.commanded_mm = tip_;
    return r;
  }
  Vec3 tip_{450, 0, 600}, target_{700, 0, 600};
};

// The cameras of configs/sim.yaml.
CameraRig sim_rig() {
  CameraRig r;  // 320 x 240, 60 deg, 13 x 20 cells
  r.cameras[0].mount = vision::look_at({-150, 100, 80}, {300, 0, 0});
  r.cameras[1].mount = vision::look_at({-150, -100, 80}, {300, 0, 0});
  return r;
}

Params defaults(const Schema& schema, const std::string& section) {
  Params p(section);
  for (const ParamSpec& s : schema)
    if (s.fallback) p.set(s.key, {*s.fallback, "default", ""});
  return p;
}

void spsa_iteration(benchmark::State& state, Robot& robot) {
  const CameraRig rig = sim_rig();
  ProjectedVision vision(defaults(calfree::schema_of<ProjectedVision::Parameters>(), "vision"),
                         {rig, robot});
  SpsaOptions o = spsa_options(SpsaKeys{}, EndCondition{}, Refinement{});  // the tuned defaults
  o.max_iterations = 1;
  o.stop_J_px = 0;  // never converged before the iteration
  // targets in the sim.yaml box that both cameras see from home
  std::vector<Vec3> targets;
  std::mt19937_64 draw(1);
  std::uniform_real_distribution<double> x(600, 900), y(-200, 200), z(450, 750);
  while (targets.size() < 32) {
    const Vec3 t(x(draw), y(draw), z(draw));
    robot.home();
    robot.scene()->set_target(t);
    Environment env(robot, vision, rig);
    if (env.observe().complete) targets.push_back(t);
  }
  long moves = 0, lost = 0, n = 0;
  for (auto _ : state) {
    state.PauseTiming();
    robot.home();
    robot.scene()->set_target(targets[n % targets.size()]);
    Environment env(robot, vision, rig);
    env.observe("start");
    Rng rng(episode_seed(7, static_cast<std::uint64_t>(n)));
    state.ResumeTiming();
    const SpsaResult r = run_spsa(env, rng, o);
    benchmark::DoNotOptimize(r.final_J);
    moves += env.moves();
    lost += r.lost;
    ++n;
  }
  state.counters["moves"] = benchmark::Counter(static_cast<double>(moves) / n);
  state.counters["lost"] = benchmark::Counter(static_cast<double>(lost) / n);
}

void BM_SpsaIteration_Pa10(benchmark::State& state) {
  Params p = defaults(calfree::schema_of<bullet_pa10::BulletPa10::Parameters>(), "robot");
  p.set("dynamics", {std::string("kinematic"), "bench", ""});
  bullet_pa10::BulletPa10 robot(p);
  spsa_iteration(state, robot);
}
BENCHMARK(BM_SpsaIteration_Pa10)->Unit(benchmark::kMicrosecond);

void BM_SpsaIteration_IdealArm(benchmark::State& state) {
  IdealArm robot;
  spsa_iteration(state, robot);
}
BENCHMARK(BM_SpsaIteration_IdealArm)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace calfree

BENCHMARK_MAIN();
