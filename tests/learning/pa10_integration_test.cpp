// Integration: the three strategies on the simulated PA-10 (Bullet, full dynamics) with the
// rendered vision (OSMesa images, marker detection), loaded as the real plugins, on the learner
// test rig. A cold episode learns a target; the same target is then a database hit, and the
// real-time mode reaches it from the table alone.
#include "support.hpp"

#include <gtest/gtest.h>

#include <optional>

namespace calfree {
namespace {

class Pa10Test : public ::testing::Test {
 protected:
  Pa10Test()
      : rig_(test::test_rig()),
        robot_(test::make_robot("bullet_pa10")),
        vision_(test::make_vision("rendered", VisionContext{rig_, *robot_})) {}

  EpisodeResult run(Learner& learner, const Database& db, std::uint64_t seed = 1) {
    robot_->home();
    robot_->scene()->set_target(target_);
    Environment env(*robot_, *vision_, rig_);
    Rng rng(seed);
    EpisodeResult r = learner.run(env, db, rng);
    trace_ = env.trace();
    return r;
  }

  CameraRig rig_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Vision> vision_;
  std::vector<TraceStep> trace_;
  const Vec3 target_{700, 50, 650};  // home is (450, 0, 600)
};

TEST_F(Pa10Test, EachStrategyReachesTheTarget) {
  auto neighbour = test::make_learner("neighbour_spsa", {{"learn_visited", false}});
  // SPSA from nothing is a random walk: over seeds 1-24, 22 converge within 100 iterations (23
  // before cut balls stayed in view, tests/vision/detector_test.cpp); of the first six, five
  // must, and the first that does teaches the rest of this test
  std::optional<EpisodeResult> first;
  std::vector<TraceStep> first_trace;
  int converged = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    EpisodeResult r = run(*neighbour, Database{}, seed);
    EXPECT_EQ(r.pattern, Pattern::Cold);
    if (!r.success) continue;
    ++converged;
    if (!first) first = std::move(r), first_trace = trace_;
  }
  EXPECT_GE(converged, 5);
  ASSERT_TRUE(first);
  const EpisodeResult& cold = *first;
  trace_ = first_trace;
  EXPECT_LT(cold.final_J, 50);
  EXPECT_LT(cold.tip_error_mm, 60);
  ASSERT_EQ(cold.samples.size(), 1u);
  EXPECT_EQ(cold.samples[0].key, trace_.front().key);

  Database db;
  db.add(cold.samples[0], 1);
  const EpisodeResult hit = run(*neighbour, db);
  EXPECT_EQ(hit.pattern, Pattern::Hit);
  EXPECT_TRUE(hit.success) << hit.message;
  EXPECT_LE(hit.moves, 3);  // one move, unless the re-rendered J lands just above stop_J

  auto realtime = test::make_learner("database_only");
  const EpisodeResult rt = run(*realtime, db);
  EXPECT_EQ(rt.pattern, Pattern::Hit);
  EXPECT_EQ(rt.moves, 1);
  EXPECT_TRUE(rt.success) << rt.message;
  EXPECT_TRUE(rt.samples.empty());

  auto spsa = test::make_learner("spsa");
  const EpisodeResult s = run(*spsa, db, 2);
  EXPECT_EQ(s.pattern, Pattern::Cold);
  EXPECT_TRUE(s.success) << s.message;
  EXPECT_GT(s.samples.size(), 1u);  // learn_visited by default
}

}  // namespace
}  // namespace calfree
