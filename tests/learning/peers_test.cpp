// The peers of `calfree compare` (issue 17) on the learner test rig (mock robot, projected
// vision; the real plugins): Broyden visual servoing from probes and from the database, the
// Jacobian the database implies, and the calibrated oracle.
#include <calfree/learning/broyden.hpp>
#include <calfree/learning/reaching.hpp>

#include "support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace calfree {
namespace {

class PeersTest : public ::testing::Test {
 protected:
  PeersTest()
      : rig_(test::test_rig()),
        robot_(test::make_robot("mock")),
        vision_(test::make_vision("projected", VisionContext{rig_, *robot_})) {}

  EpisodeResult run(Learner& learner, const Database& db, const Vec3& target) {
    robot_->home();
    robot_->scene()->set_target(target);
    Environment env(*robot_, *vision_, rig_);
    Rng rng(1);
    return learner.run(env, db, rng);
  }
  // Targets spread over the test rig's box in view of both cameras from home.
  std::vector<Vec3> targets(int n) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> x(620, 800), y(-80, 80), z(560, 700);
    std::vector<Vec3> out;
    while (static_cast<int>(out.size()) < n) {
      const Vec3 t(x(rng), y(rng), z(rng));
      robot_->home();
      robot_->scene()->set_target(t);
      Environment env(*robot_, *vision_, rig_);
      if (env.observe().complete) out.push_back(t);
    }
    return out;
  }

  CameraRig rig_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Vision> vision_;
};

double median(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The goal for Broyden from cold: at least 95 % reached, median at most 15 moves (probes
// included), and what it found is stored like SPSA's (the start key first).
TEST_F(PeersTest, BroydenFromProbesReachesMostTargetsInFewMoves) {
  auto broyden = test::make_learner("broyden", {});
  std::vector<int> moves;
  int reached = 0;
  for (const Vec3& t : targets(60)) {
    const EpisodeResult r = run(*broyden, Database{}, t);
    EXPECT_EQ(r.pattern, Pattern::Cold);
    if (!r.success) continue;
    ++reached;
    moves.push_back(r.moves);
    ASSERT_FALSE(r.samples.empty());
    EXPECT_LT((r.samples.front().deviation_mm - r.deviation_mm).norm(), 1e-9);
  }
  EXPECT_GE(reached, 57) << "of 60";
  EXPECT_LE(median(moves), 15);
  RecordProperty("reached", reached);
  RecordProperty("median_moves", std::to_string(median(moves)));
}

// For a database whose samples follow an exact affine law d = a + B p, the Jacobian it implies is
// -B^+ (moving by dx changes the deviation to the goal by -dx).
TEST(BroydenJacobian, FromAnAffineDatabaseIsMinusThePseudoInverseOfItsSlopes) {
  Mat34 B;
  B << 0.8, 0.1, -0.3, 0.0, 0.05, 0.9, 0.1, 0.4, -0.2, 0.0, 0.7, -0.6;
  const Vec3 a(12, -4, 7);
  Database db;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 6);
  const Key key{1, 0, 1, 0};
  for (int i = 0; i < 200; ++i) {
    const Vec4 p(n(rng), n(rng), n(rng), n(rng));
    db.add(Sample{key, a + B * p, 10, p, true}, i);
  }
  AnswerOptions o = db.answer_options();
  o.ridge_px2 = 0;  // the exact slopes
  db.set_answer_options(o);
  View view;
  view.complete = true;
  view.key = key;
  view.obs.cameras[0].tip.px = Vec2(160, 120);
  view.obs.cameras[0].target.px = Vec2(163, 118);
  view.obs.cameras[1].tip.px = Vec2(160, 120);
  view.obs.cameras[1].target.px = Vec2(158, 121);
  const auto A = jacobian_from_database(db, view, 0);
  ASSERT_TRUE(A.has_value());
  const Eigen::Matrix<double, 4, 3> want = -B.transpose() * (B * B.transpose()).inverse();
  EXPECT_LT((*A - want).norm(), 1e-6 * want.norm()) << *A;
  // B A = -I: a move dx changes the deviation by -dx
  EXPECT_LT((B * *A + Eigen::Matrix3d::Identity()).norm(), 1e-6);
  // a database that answers with cell means implies none
  o.mode = AnswerOptions::Mode::Mean;
  db.set_answer_options(o);
  EXPECT_FALSE(jacobian_from_database(db, view, 0).has_value());
}

// The oracle with the true cameras reaches from home in one or two moves (two where its first
// goal puts the marker in front of the ball for a camera); without a simulated scene it refuses
// with the reason.
TEST_F(PeersTest, CalibratedOracleMovesOnceOrTwiceAndNeedsASimulation) {
  auto oracle = test::make_learner("calibrated", {});
  int reached = 0;
  std::vector<int> moves;
  const auto ts = targets(40);
  for (const Vec3& t : ts) {
    const EpisodeResult r = run(*oracle, Database{}, t);
    reached += r.success;
    moves.push_back(r.moves);
    EXPECT_TRUE(r.samples.empty()) << "the oracle teaches the database nothing";
  }
  EXPECT_GE(reached, 39);
  EXPECT_LE(median(moves), 2);
  EXPECT_LE(*std::max_element(moves.begin(), moves.end()), 4);
  test::PointRobot blind;  // no scene
  auto blind_vision = test::make_vision("projected", VisionContext{rig_, *robot_});
  Environment env(blind, *blind_vision, rig_);
  Rng rng(1);
  try {
    oracle->run(env, Database{}, rng);
    FAIL() << "no refusal";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("learner 'calibrated' needs a simulated robot"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace calfree
