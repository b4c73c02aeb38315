// SPSA through the Environment on analytic functions of the tip position: the sign vector, the
// exact moves of eq. (4), convergence on a bowl and on the cone J = |Ax| + |Bx|, the gains, the
// largest step and the lost-target policy.
#include <calfree/learning/spsa.hpp>

#include "support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace calfree {
namespace {

using test::AnalyticVision;
using test::PointRobot;

TEST(SignVector, ElementsArePlusOrMinusOneUnbiasedAndIndependent) {
  Rng rng(42);
  constexpr int kN = 80000;
  Vec3 sum = Vec3::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  std::array<int, 8> patterns{};
  for (int i = 0; i < kN; ++i) {
    const Vec3 s = draw_sign_vector(rng);
    for (int j = 0; j < 3; ++j) ASSERT_TRUE(s[j] == 1.0 || s[j] == -1.0);
    sum += s;
    outer += s * s.transpose();
    ++patterns[(s[0] > 0) | ((s[1] > 0) << 1) | ((s[2] > 0) << 2)];
  }
  // means 0 and E[s s^T] = I: 5 sigma bounds (sigma of a mean of +-1 is 1/sqrt(N))
  const double bound = 5.0 / std::sqrt(kN);
  for (int j = 0; j < 3; ++j) EXPECT_LT(std::abs(sum[j] / kN), bound);
  const Eigen::Matrix3d cov = outer / kN;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      if (a == b)
        EXPECT_EQ(cov(a, b), 1.0);
      else
        EXPECT_LT(std::abs(cov(a, b)), bound);
    }
  // all 8 sign patterns equally likely: chi-square with 7 degrees of freedom, p = 0.001 at 24.3
  double chi2 = 0;
  const double expect = kN / 8.0;
  for (int c : patterns) chi2 += (c - expect) * (c - expect) / expect;
  EXPECT_LT(chi2, 24.3);
  // one draw per vector, reproducible from the seed
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(draw_sign_vector(a), draw_sign_vector(b));
  Rng c(7);
  draw_sign_vector(c);
  Rng d(7);
  d.discard(1);
  EXPECT_EQ(c(), d());
}

TEST(SpsaGains, ConstantByDefaultAndSpallsDecayOnRequest) {
  SpsaOptions o;
  o.c_mm = 30;
  o.alpha = 2;
  for (int k : {0, 5, 50}) {
    EXPECT_EQ(spsa_gains(o, k).c_mm, 30);
    EXPECT_EQ(spsa_gains(o, k).alpha, 2);
  }
  o.decay = true;
  o.decay_A = 10;
  EXPECT_DOUBLE_EQ(spsa_gains(o, 0).c_mm, 30);
  EXPECT_DOUBLE_EQ(spsa_gains(o, 0).alpha, 2 / std::pow(11.0, 0.602));
  EXPECT_DOUBLE_EQ(spsa_gains(o, 9).c_mm, 30 / std::pow(10.0, 0.101));
  EXPECT_DOUBLE_EQ(spsa_gains(o, 9).alpha, 2 / std::pow(20.0, 0.602));
}

CameraRig rig() { return CameraRig{}; }

// J = |A e| + |B e| with e = goal - tip: the cone of the issue, what two cameras see near the goal.
struct Cone {
  Eigen::Matrix<double, 2, 3> A, B;
  Vec3 goal;
  double J(const Vec3& tip) const { return (A * (goal - tip)).norm() + (B * (goal - tip)).norm(); }
};

Cone make_cone(const Vec3& goal) {
  Cone c;
  c.A << 0.9, -0.6, 0.1,  //
      0.1, 0.2, -0.8;
  c.B << 0.9, 0.6, -0.1,  //
      -0.1, 0.2, -0.8;
  c.goal = goal;
  return c;
}

TEST(Spsa, FirstIterationMovesExactlyByEquationFour) {
  const Cone cone = make_cone(Vec3(100, -40, 60));
  PointRobot robot;
  AnalyticVision vision(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); });
  Environment env(robot, vision, rig());
  env.observe("start");
  SpsaOptions o;
  o.c_mm = 30;
  o.alpha = 2.0;
  o.stop_J_px = 0.1;
  o.max_iterations = 1;
  Rng rng(5), same(5);
  const SpsaResult r = run_spsa(env, rng, o);
  const Vec3 s = draw_sign_vector(same);
  ASSERT_EQ(robot.commands.size(), 2u);
  EXPECT_EQ(robot.commands[0], 30.0 * s);  // c s_t
  const double J0 = cone.J(Vec3::Zero()), Jp = cone.J(30.0 * s);
  const Vec3 q = -2.0 * (Jp - J0) / 30.0 * s - 30.0 * s;  // eq. (4)
  EXPECT_LT((robot.commands[1] - q).norm(), 1e-12);
  ASSERT_EQ(r.log.size(), 1u);
  EXPECT_EQ(r.log[0].s, s);
  EXPECT_NEAR(r.log[0].J, J0, 1e-12);
  EXPECT_NEAR(r.log[0].J_perturbed, Jp, 1e-12);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_EQ(env.moves(), 2);
  EXPECT_EQ(env.observations(), 3);  // J(w_0), J(w_0 + c s_0), J(w_1)
  EXPECT_NE(r.message.find("not converged after 1 iterations"), std::string::npos);
}

struct Outcome {
  bool converged;
  double error_mm;
  int iterations;
};

template <typename Fa, typename Fb>
Outcome run_on(Fa fa, Fb fb, const Vec3& goal, const SpsaOptions& o, std::uint64_t seed) {
  PointRobot robot;
  AnalyticVision vision(robot, fa, fb);
  Environment env(robot, vision, rig(), EpisodeLimits{100000, 100000});
  env.observe("start");
  Rng rng(seed);
  const SpsaResult r = run_spsa(env, rng, o);
  return {r.converged, (env.tip_mm() - goal).norm(), r.iterations};
}

TEST(Spsa, ConvergesOnABowl) {
  // J = |e|^2 / 40 + 0 (camera B sees the target on the tip): a smooth bowl
  int converged = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Vec3 goal(120.0 * std::cos(seed), 80.0 * std::sin(seed), 50.0 - 5.0 * seed);
    auto fa = [&](const Vec3& t) -> Vec2 { return Vec2((goal - t).squaredNorm() / 40.0, 0); };
    auto fb = [](const Vec3&) -> Vec2 { return Vec2::Zero(); };
    SpsaOptions o;
    o.c_mm = 2;
    o.alpha = 10;
    o.stop_J_px = 0.05;  // |e| < 1.4 mm
    o.max_iterations = 500;
    const Outcome r = run_on(fa, fb, goal, o, seed);
    converged += r.converged;
    if (r.converged) {
      EXPECT_LT(r.error_mm, std::sqrt(0.05 * 40) + 1e-9);
    }
  }
  EXPECT_EQ(converged, 20);
}

TEST(Spsa, ConvergesOnTheConeWithConstantAndWithDecayingGains) {
  // the cone's gradient never shrinks, so constant gains end in a random walk of step ~ alpha |g|
  // around the goal: they converge when that step is near the stop radius; decaying gains shrink
  // it and converge to a tighter stop_J
  for (bool decay : {false, true}) {
    int converged = 0;
    double iterations = 0;
    for (std::uint64_t seed = 1; seed <= 30; ++seed) {
      const Cone cone =
          make_cone(Vec3(150.0 + 5.0 * seed, 100.0 * std::sin(seed), 80.0 * std::cos(seed)));
      SpsaOptions o;
      o.c_mm = 10;
      o.alpha = decay ? 40 : 4;
      o.decay = decay;
      o.decay_A = 10;
      o.stop_J_px = decay ? 4 : 8;
      o.max_iterations = 2000;
      const Outcome r = run_on([&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
                               [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); },
                               cone.goal, o, seed);
      converged += r.converged;
      iterations += r.iterations;
      // J bounds the distance: J >= 0.93 |e| on this cone
      if (r.converged) {
        EXPECT_LT(r.error_mm, o.stop_J_px / 0.9);
      }
    }
    EXPECT_EQ(converged, 30) << (decay ? "decaying" : "constant") << " gains";
    EXPECT_LT(iterations / 30, 400) << (decay ? "decaying" : "constant") << " gains";
  }
}

TEST(Spsa, SameSeedSameRun) {
  const Cone cone = make_cone(Vec3(200, 50, -30));
  auto run = [&](std::uint64_t seed) {
    PointRobot robot;
    AnalyticVision vision(
        robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
        [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); });
    Environment env(robot, vision, rig(), EpisodeLimits{5000, 5000});
    env.observe();
    Rng rng(seed);
    SpsaOptions o;
    o.c_mm = 10;
    o.alpha = 8;
    o.stop_J_px = 2;
    run_spsa(env, rng, o);
    return robot.commands;
  };
  EXPECT_EQ(run(3), run(3));
  EXPECT_NE(run(3), run(4));
}

TEST(Spsa, LargestStepShortensTheUpdate) {
  const Cone cone = make_cone(Vec3(400, 0, 0));
  PointRobot robot;
  AnalyticVision vision(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); });
  Environment env(robot, vision, rig(), EpisodeLimits{5000, 5000});
  env.observe();
  Rng rng(1);
  SpsaOptions o;
  o.c_mm = 10;
  o.alpha = 500;  // huge steps, cut to 7 mm
  o.max_step_mm = 7;
  o.max_iterations = 20;
  const SpsaResult r = run_spsa(env, rng, o);
  for (const SpsaIteration& it : r.log) EXPECT_LE(it.step_mm.norm(), 7 + 1e-9);
  for (std::size_t i = 1; i < robot.commands.size(); i += 2) {
    const Vec3 update = robot.commands[i] + robot.commands[i - 1];  // dw_t = q_t + c s_t
    EXPECT_LE(update.norm(), 7 + 1e-9);
  }
}

TEST(Spsa, LostTargetReturnsToTheLastGoodPositionAndDrawsAgain) {
  // camera A loses the target whenever the tip is above z = 5: perturbations with s_z = +1 from
  // z = 0 leave the view
  const Cone cone = make_cone(Vec3(150, 30, -60));
  PointRobot robot;
  AnalyticVision vision(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); },
      [](const Vec3& t) { return t.z() <= 5; });
  Environment env(robot, vision, rig(), EpisodeLimits{20000, 20000});
  env.observe();
  Rng rng(9);
  SpsaOptions o;
  o.c_mm = 10;
  o.alpha = 4;
  o.stop_J_px = 8;
  o.max_iterations = 2000;
  o.max_lost = 2000;
  const SpsaResult r = run_spsa(env, rng, o);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_GT(r.lost, 0);
  // after every lost perturbation the next observation is a return to where the target was
  // seen; a lost update is first halved (ALostUpdateIsHalvedBeforeTheRunGoesBack)
  const auto& trace = env.trace();
  for (std::size_t i = 0; i + 1 < trace.size(); ++i) {
    if (trace[i].complete) continue;
    if (trace[i].action == "update" && trace[i + 1].action == "update") continue;
    EXPECT_EQ(trace[i + 1].action, "return");
    EXPECT_TRUE(trace[i + 1].complete);
    EXPECT_LE(trace[i + 1].tip_mm.z(), 5);
  }
  int lost_logged = 0;
  for (const auto& it : r.log) lost_logged += it.lost;
  EXPECT_EQ(lost_logged, r.lost);
}

TEST(Spsa, ALostUpdateIsHalvedBeforeTheRunGoesBack) {
  // the target leaves camera A past x = 60: from x = 0 an update of more than 60 mm toward the
  // goal (x = 150) loses it, and half of it does not
  const Cone cone = make_cone(Vec3(150, 0, 0));
  PointRobot robot;
  AnalyticVision vision(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); },
      [](const Vec3& t) { return t.x() <= 60; });
  Environment env(robot, vision, rig(), EpisodeLimits{20000, 20000});
  env.observe();
  Rng rng(3);
  SpsaOptions o;
  o.c_mm = 10;
  o.alpha = 40;  // long steps: the first updates overshoot x = 60
  o.stop_J_px = 1;
  o.max_iterations = 30;
  o.max_lost = 2000;
  run_spsa(env, rng, o);
  const auto& trace = env.trace();
  int halved = 0;
  for (std::size_t i = 1; i + 1 < trace.size(); ++i)
    if (!trace[i].complete && trace[i].action == "update" && trace[i + 1].action == "update") {
      // half way back from where the update led, toward where it started
      ++halved;
      EXPECT_LT(trace[i + 1].tip_mm.x(), trace[i].tip_mm.x());
    }
  EXPECT_GT(halved, 0);
}

TEST(Spsa, LostTargetWithOnLostStopEndsTheRun) {
  const Cone cone = make_cone(Vec3(150, 30, -60));
  PointRobot robot;
  // on_lost = stop through a vision that loses the target after the first observation
  int calls = 0;
  test::AnalyticVision flaky(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); },
      [&](const Vec3&) { return calls++ == 0; });
  Environment env3(robot, flaky, rig());
  env3.observe();
  Rng rng(1);
  SpsaOptions o;
  o.on_lost = SpsaOptions::OnLost::Stop;
  const SpsaResult r = run_spsa(env3, rng, o);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.lost, 1);
  EXPECT_NE(r.message.find("not seen during a perturbation: target in camera A"), std::string::npos)
      << r.message;
  EXPECT_EQ(env3.moves(), 1);
  // on_lost = return gives up after max_lost returns when the target never comes back
  calls = 0;
  PointRobot robot2;
  test::AnalyticVision gone(
      robot2, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); },
      [&](const Vec3& t) { return t.norm() < 1e-9; });  // seen only at the start position
  Environment env4(robot2, gone, rig());
  env4.observe();
  SpsaOptions o2;
  o2.max_lost = 3;
  const SpsaResult r2 = run_spsa(env4, rng, o2);
  EXPECT_FALSE(r2.converged);
  EXPECT_EQ(r2.lost, 4);
  EXPECT_NE(r2.message.find("giving up"), std::string::npos) << r2.message;
  EXPECT_LT((env4.tip_mm()).norm(), 1e-9);  // back at the last good position... not moved on
}

TEST(Spsa, BudgetOfTheEnvironmentStopsTheRun) {
  const Cone cone = make_cone(Vec3(500, 0, 0));
  PointRobot robot;
  AnalyticVision vision(
      robot, [&](const Vec3& t) -> Vec2 { return cone.A * (cone.goal - t); },
      [&](const Vec3& t) -> Vec2 { return cone.B * (cone.goal - t); });
  Environment env(robot, vision, rig(), EpisodeLimits{6, 100});
  env.observe();
  Rng rng(1);
  SpsaOptions o;
  o.alpha = 0.01;
  EXPECT_THROW(run_spsa(env, rng, o), EpisodeStopped);
  EXPECT_EQ(env.moves(), 6);
}

}  // namespace
}  // namespace calfree
