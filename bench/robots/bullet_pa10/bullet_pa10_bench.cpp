// Benchmarks of the bullet_pa10 backend: the median time of one 50 mm move_by (full dynamics and
// kinematic), the IK iterations it takes, and its parts (an IK solve, a collision check answered
// by the bounds or by Bullet).
#include "bullet_pa10.hpp"
#include "world.hpp"

#include <benchmark/benchmark.h>

namespace calfree::bullet_pa10 {
namespace {

Params params(const std::string& dynamics) {
  Params p("robot");
  for (const auto& s : calfree::schema_of<BulletPa10::Parameters>())
    p.set(s.key, {*s.fallback, "default", ""});
  p.set("dynamics", {dynamics, "bench", ""});
  return p;
}

// Alternates +50 and -50 mm along a direction that changes every pair of moves, so every move is
// a real 50 mm move from a settled pose and the arm stays in the working region.
void move_50mm(benchmark::State& state, const std::string& dynamics) {
  BulletPa10 robot(params(dynamics));
  robot.move_by(Vec3(250, 0, 0));  // to (700, 0, 600), the middle of the region
  const Vec3 dirs[] = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ(), Vec3(1, 1, 1).normalized(),
                       Vec3(1, -1, 0.5).normalized()};
  long moves = 0, iterations = 0, failed = 0;
  double robot_time = 0;
  for (auto _ : state) {
    const Vec3 d = dirs[(moves / 2) % 5] * (moves % 2 ? -50.0 : 50.0);
    const double t0 = robot.state().time_s;
    const MoveResult r = robot.move_by(d);
    robot_time += robot.state().time_s - t0;
    benchmark::DoNotOptimize(r.tip_mm);
    iterations += r.ik_iterations;
    failed += r.status != MoveStatus::Reached;
    ++moves;
  }
  state.counters["ik_iterations"] = benchmark::Counter(static_cast<double>(iterations) / moves);
  state.counters["robot_s"] = benchmark::Counter(robot_time / moves);
  state.counters["failed"] = benchmark::Counter(static_cast<double>(failed));
}

void BM_MoveBy50mm_Full(benchmark::State& state) { move_50mm(state, "full"); }
void BM_MoveBy50mm_Kinematic(benchmark::State& state) { move_50mm(state, "kinematic"); }

void BM_Ik50mm(benchmark::State& state) {
  BulletPa10 robot(params("kinematic"));
  robot.move_by(Vec3(250, 0, 0));
  Ik ik(robot.chain(), IkOptions{});
  const Eigen::VectorXd q0 = robot.joints();
  Pose goal = robot.chain().tip_pose(q0);
  goal.translation() += Vec3(0.05, 0, 0);
  long iterations = 0, n = 0;
  for (auto _ : state) {
    const IkResult r = ik.solve(q0, goal, robot.home_joints());
    benchmark::DoNotOptimize(r.q.data());
    iterations += r.iterations;
    ++n;
  }
  state.counters["ik_iterations"] = benchmark::Counter(static_cast<double>(iterations) / n);
}

// One collision check of the arm against the table, the floor and itself. Arg 0: poses around
// home (a few mm apart, so every query is a new pose), answered by the bounding capsules and
// boxes; arg 1: a pose with the forearm in the table, answered by Bullet.
void BM_CollisionCheck(benchmark::State& state) {
  BulletPa10 robot(params("kinematic"));
  WorldOptions wo;
  wo.table_box = {Vec3(0.35, -0.6, 0), Vec3(1.15, 0.6, 0.25)};
  CollisionChecker checker(robot.chain(), wo);
  Eigen::VectorXd q = robot.joints();
  if (state.range(0)) {
    while (checker.contacts(q).empty() && q[1] < 1.5) q[1] += 0.02;  // lean forward into it
    if (checker.contacts(q).empty()) state.SkipWithError("found no pose touching the table");
  }
  std::vector<Eigen::VectorXd> poses(16, q);
  for (std::size_t i = 0; i < poses.size(); ++i) poses[i][3] += 0.001 * static_cast<double>(i);
  const long before = checker.bullet_queries();
  std::size_t i = 0, contacts = 0;
  for (auto _ : state) contacts += checker.contacts(poses[i++ & 15]).size();
  state.counters["bullet"] = benchmark::Counter(
      static_cast<double>(checker.bullet_queries() - before) / static_cast<double>(i));
  state.counters["contacts"] =
      benchmark::Counter(static_cast<double>(contacts) / static_cast<double>(i));
}

BENCHMARK(BM_MoveBy50mm_Full)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MoveBy50mm_Kinematic)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Ik50mm)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CollisionCheck)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace calfree::bullet_pa10

BENCHMARK_MAIN();
