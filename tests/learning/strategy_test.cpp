// The three learner strategies on the mock robot with the projected vision (both loaded as the
// real plugins), on the learner test rig: each movement pattern reached on purpose and
// classified right, the samples each returns, the real-time mode, and learning over episodes.
#include <calfree/learning/reaching.hpp>

#include "database_only_learner.hpp"
#include "neighbour_spsa_learner.hpp"
#include "spsa_learner.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace calfree {
namespace {

// The paper's learning: one sample per converged episode, under the start key, and its fixed
// end condition (stop_J px).
const std::map<std::string, ParamValue> kPaperSamples{{"learn_visited", false}, {"stop_ball", 0.0}};

class StrategyTest : public ::testing::Test {
 protected:
  StrategyTest()
      : rig_(test::test_rig()),
        robot_(test::make_robot("mock")),
        vision_(test::make_vision("projected", VisionContext{rig_, *robot_})) {}

  // One episode from home toward `target`.
  EpisodeResult run(Learner& learner, const Database& db, const Vec3& target,
                    std::uint64_t seed = 1) {
    robot_->home();
    robot_->scene()->set_target(target);
    env_ = std::make_unique<Environment>(*robot_, *vision_, rig_);
    Rng rng(seed);
    return learner.run(*env_, db, rng);
  }
  // The key the cameras see from home for `target`.
  Key start_key(const Vec3& target) {
    robot_->home();
    robot_->scene()->set_target(target);
    Environment env(*robot_, *vision_, rig_);
    const View& v = env.observe();
    EXPECT_TRUE(v.complete);
    return v.key;
  }
  // The view half way from home along `deviation` toward target_.
  View half_way(const Vec3& deviation) {
    robot_->home();
    robot_->scene()->set_target(target_);
    Environment probe(*robot_, *vision_, rig_);
    probe.move_by(0.5 * deviation);
    return probe.observe();
  }
  // A database holding the deviation a cold episode learned for `target`.
  Database learned(const Vec3& target, Vec3* deviation = nullptr) {
    SpsaLearner::Parameters o;
    o.refine.learn_visited = false;  // the paper's one sample per episode
    SpsaLearner cold(o);
    const EpisodeResult r = run(cold, Database{}, target);
    EXPECT_TRUE(r.success) << r.message;
    EXPECT_EQ(r.samples.size(), 1u);
    Database db;
    for (const Sample& s : r.samples) db.add(s, 1);
    if (deviation) *deviation = r.deviation_mm;
    return db;
  }

  CameraRig rig_;
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Vision> vision_;
  std::unique_ptr<Environment> env_;
  const Vec3 target_{700, 50, 650};
};

TEST_F(StrategyTest, PluginsLoadWithTheirSchemas) {
  for (const char* name : {"spsa", "neighbour_spsa", "database_only"}) {
    const PluginManifest& mf = test::load_plugin(name);
    EXPECT_EQ(mf.kind, PluginKind::Learner);
    const Schema schema = mf.schema();
    bool has_stop = false, has_alpha = false, has_window = false;
    for (const ParamSpec& s : schema) {
      EXPECT_FALSE(s.doc.empty()) << name << "." << s.key;
      EXPECT_TRUE(s.fallback.has_value()) << name << "." << s.key;
      has_stop = has_stop || (s.key == "stop_J" && s.unit == "px");
      has_alpha = has_alpha || (s.key == "spsa.alpha" && s.unit == "mm^2/px");
      has_window = has_window || (s.key == "search_window" && s.unit == "cells");
    }
    EXPECT_TRUE(has_stop) << name;
    EXPECT_EQ(has_alpha, std::string(name) != "database_only") << name;
    EXPECT_EQ(has_window, std::string(name) != "spsa") << name;
    EXPECT_NE(test::make_learner(name), nullptr);
  }
  // keys reach the options
  const Params p = test::params_from(schema_of<NeighbourSpsaLearner::Parameters>(), "learner",
                                     {{"stop_J", 12.5},
                                      {"search_window", std::int64_t{3}},
                                      {"spsa.on_lost", std::string("stop")},
                                      {"spsa.decay", true},
                                      {"learn_visited", true}});
  const NeighbourSpsaLearner::Parameters o = NeighbourSpsaLearner(p).parameters();
  EXPECT_EQ(o.end.stop_J_px(), 12.5);
  EXPECT_EQ(o.spsa_options().stop_J_px, 12.5);
  EXPECT_EQ(o.moves.search_window, 3);
  EXPECT_EQ(o.spsa.on_lost, SpsaOptions::OnLost::Stop);
  EXPECT_TRUE(o.spsa.decay);
  EXPECT_TRUE(o.refine.learn_visited);
}

// The paper's numbers in its own units (configs/paper.yaml): the learner works in px and mm, so
// stop_J, c, alpha and max_step are converted once, here.
TEST_F(StrategyTest, KeysInThePapersUnitsBecomePxAndMm) {
  const Params p = test::params_from(schema_of<NeighbourSpsaLearner::Parameters>(), "learner",
                                     {{"J_unit_px", 0.16},
                                      {"length_unit_mm", 0.5},
                                      {"stop_J", 500.0},
                                      {"spsa.c_mm", 30.0},
                                      {"spsa.alpha", 2.0},
                                      {"spsa.max_step_mm", 40.0}});
  const NeighbourSpsaLearner::Parameters p_ = NeighbourSpsaLearner(p).parameters();
  const SpsaOptions o = p_.spsa_options();
  EXPECT_DOUBLE_EQ(p_.end.stop_J_px(), 80.0);  // 500 units of 0.16 px
  EXPECT_DOUBLE_EQ(o.stop_J_px, 80.0);         // the SPSA's end condition is the same
  EXPECT_DOUBLE_EQ(o.c_mm, 15.0);              // 30 units of 0.5 mm
  EXPECT_DOUBLE_EQ(o.max_step_mm, 20.0);
  // dw = -alpha dJ / c s in units is -alpha L^2 / J_px * dJ[px] / c[mm] s in mm
  EXPECT_DOUBLE_EQ(o.alpha, 2.0 * 0.5 * 0.5 / 0.16);
  // database_only has no SPSA, but its end condition is in the same units
  const Params d = test::params_from(schema_of<DatabaseOnlyLearner::Parameters>(), "learner",
                                     {{"J_unit_px", 0.16}, {"stop_J", 500.0}});
  EXPECT_DOUBLE_EQ(DatabaseOnlyLearner(d).parameters().end.stop_J_px(), 80.0);
}

TEST_F(StrategyTest, ColdWhenTheDatabaseIsEmpty) {
  const Key key = start_key(target_);
  auto learner = test::make_learner("neighbour_spsa", kPaperSamples);
  const EpisodeResult r = run(*learner, Database{}, target_);
  EXPECT_EQ(r.pattern, Pattern::Cold);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_LT(r.final_J, 50);
  // touching the ball (radius 20 mm) with the marker (10 mm), about: J < 50 px admits a tip a
  // little farther (50.6 mm here since SPSA halves an update that loses the target)
  EXPECT_LT(r.tip_error_mm, 55);
  EXPECT_EQ(r.moves, env_->moves());
  EXPECT_EQ(r.observations, env_->observations());
  EXPECT_GT(r.moves, 2);
  ASSERT_EQ(r.samples.size(), 1u);
  EXPECT_EQ(r.samples[0].key, key);
  EXPECT_EQ(r.samples[0].deviation_mm, r.deviation_mm);
  EXPECT_EQ(r.samples[0].final_J, r.final_J);
  EXPECT_LT((r.deviation_mm - (env_->tip_mm() - Vec3(450, 0, 600))).norm(), 1e-9);
  EXPECT_EQ(env_->trace().front().action, "start");
  // by default every visited position adds a sample; the start's comes first
  auto visited = test::make_learner("neighbour_spsa");
  const EpisodeResult v = run(*visited, Database{}, target_);
  ASSERT_TRUE(v.success) << v.message;
  EXPECT_GT(v.samples.size(), 1u);
  EXPECT_EQ(v.samples[0].key, key);
  EXPECT_EQ(v.samples[0].deviation_mm, v.deviation_mm);
}

TEST_F(StrategyTest, HitMovesOnceAndLeavesTheDatabaseAlone) {
  Vec3 deviation;
  const Database db = learned(target_, &deviation);
  auto learner = test::make_learner("neighbour_spsa");
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Hit);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.moves, 1);
  EXPECT_EQ(r.observations, 2);
  EXPECT_LT((r.deviation_mm - deviation).norm(), 1e-9);
  EXPECT_TRUE(r.samples.empty());  // "Then the database does not modified"
  EXPECT_EQ(env_->trace().back().action, "database");
  // learn_hits stores it anyway
  auto storing =
      test::make_learner("neighbour_spsa", {{"learn_hits", true}, {"learn_visited", false}});
  const EpisodeResult s = run(*storing, db, target_);
  EXPECT_EQ(s.pattern, Pattern::Hit);
  ASSERT_EQ(s.samples.size(), 1u);
  EXPECT_LT((s.samples[0].deviation_mm - deviation).norm(), 1e-9);
}

TEST_F(StrategyTest, HitThatMissesIsRefinedBySpsaAndStored) {
  Vec3 deviation;
  Database db = learned(target_, &deviation);
  const Key key = start_key(target_);
  Cell off = *db.find(key);
  off.mean_mm -= Vec3(60, 0, 40);  // a poor datum
  db.put(key, off);
  auto learner = test::make_learner("neighbour_spsa", kPaperSamples);
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Hit);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_GT(r.moves, 1);
  ASSERT_EQ(r.samples.size(), 1u);
  EXPECT_EQ(r.samples[0].key, key);
  EXPECT_EQ(r.samples[0].deviation_mm, r.deviation_mm);
  EXPECT_EQ(env_->trace()[1].action, "database");
}

TEST_F(StrategyTest, NeighbourMovesByTheNearbyDatumThenRefines) {
  Vec3 deviation;
  const Database exact = learned(target_, &deviation);
  const Key key = start_key(target_);
  Database db;
  Key near = key;
  near.ax += 1;
  near.by -= 1;
  Cell c = *exact.find(key);
  c.mean_mm += Vec3(0, 25, 0);
  db.put(near, c);
  auto learner = test::make_learner("neighbour_spsa", kPaperSamples);
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Neighbour);
  ASSERT_TRUE(r.success) << r.message;
  ASSERT_GE(env_->trace().size(), 2u);
  EXPECT_EQ(env_->trace()[1].action, "neighbour");
  EXPECT_LT((env_->trace()[1].tip_mm - (Vec3(450, 0, 600) + c.mean_mm)).norm(), 1e-9);
  ASSERT_EQ(r.samples.size(), 1u);
  EXPECT_EQ(r.samples[0].key, key);  // stored under the start key, not the neighbour's
  // outside the search area it is cold
  auto narrow = test::make_learner("neighbour_spsa", {{"search_window", std::int64_t{0}}});
  EXPECT_EQ(run(*narrow, db, target_).pattern, Pattern::Cold);
}

TEST_F(StrategyTest, SpsaIgnoresTheDatabase) {
  const Database db = learned(target_);
  auto learner = test::make_learner("spsa");
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Cold);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_GT(r.moves, 1);
  ASSERT_GE(r.samples.size(), 1u);
  EXPECT_EQ(r.samples[0].key, start_key(target_));
}

TEST_F(StrategyTest, DatabaseOnlyHitNeighbourAndMiss) {
  Vec3 deviation;
  const Database db = learned(target_, &deviation);
  auto learner = test::make_learner("database_only");
  EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Hit);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.moves, 1);
  EXPECT_EQ(r.observations, 2);
  EXPECT_TRUE(r.samples.empty());
  // a datum one cell away: one move by it, whatever J it leaves
  const Key key = start_key(target_);
  Database shifted;
  Key near = key;
  near.bx -= 1;
  shifted.put(near, *db.find(key));
  r = run(*learner, shifted, target_);
  EXPECT_EQ(r.pattern, Pattern::Neighbour);
  EXPECT_EQ(r.moves, 1);
  EXPECT_TRUE(r.samples.empty());
  // nothing near: a miss, no move
  Database far;
  Key away = key;
  away.ax += 5;
  far.put(away, *db.find(key));
  r = run(*learner, far, target_);
  EXPECT_EQ(r.pattern, Pattern::Miss);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.moves, 0);
  EXPECT_EQ(r.observations, 1);
  EXPECT_NE(r.message.find("no datum for key"), std::string::npos) << r.message;
  r = run(*learner, Database{}, target_);
  EXPECT_EQ(r.pattern, Pattern::Miss);
}

TEST_F(StrategyTest, LearnVisitedYieldsASamplePerVisitedPosition) {
  auto learner = test::make_learner("spsa", {{"learn_visited", true}});
  const EpisodeResult r = run(*learner, Database{}, target_);
  ASSERT_TRUE(r.success) << r.message;
  ASSERT_GT(r.samples.size(), 3u);
  const Vec3 goal = env_->tip_mm();
  EXPECT_EQ(r.samples[0].key, env_->trace().front().key);
  EXPECT_EQ(r.samples[0].deviation_mm, r.deviation_mm);
  // every sample: a position seen completely on the way, its key, the move from it to the goal
  std::size_t complete = 0;
  for (const TraceStep& t : env_->trace()) complete += t.complete;
  EXPECT_LE(r.samples.size(), complete);
  for (const Sample& s : r.samples) {
    bool found = false;
    for (const TraceStep& t : env_->trace())
      found = found ||
              (t.complete && t.key == s.key && (goal - t.tip_mm - s.deviation_mm).norm() < 1e-9);
    EXPECT_TRUE(found) << "sample for key (" << s.key.ax << ", " << s.key.ay << ", " << s.key.bx
                       << ", " << s.key.by << ")";
  }
}

TEST_F(StrategyTest, TargetOutOfViewAtTheStart) {
  const Vec3 behind(300, 0, 600);  // behind the tip, beside the cameras' backs
  for (const char* name : {"spsa", "neighbour_spsa", "database_only"}) {
    auto learner = test::make_learner(name);
    const EpisodeResult r = run(*learner, Database{}, behind);
    EXPECT_FALSE(r.success) << name;
    EXPECT_EQ(r.moves, 0) << name;
    EXPECT_TRUE(r.samples.empty()) << name;
    EXPECT_NE(r.message.find("at the start"), std::string::npos) << r.message;
    EXPECT_EQ(r.pattern, std::string(name) == "database_only" ? Pattern::Miss : Pattern::Cold);
  }
}

TEST_F(StrategyTest, SameSeedSameEpisode) {
  auto learner = test::make_learner("neighbour_spsa");
  const EpisodeResult a = run(*learner, Database{}, target_, 77);
  const auto trace_a = env_->trace();
  const EpisodeResult b = run(*learner, Database{}, target_, 77);
  EXPECT_EQ(a.moves, b.moves);
  EXPECT_EQ(a.deviation_mm, b.deviation_mm);
  EXPECT_EQ(a.final_J, b.final_J);
  ASSERT_EQ(trace_a.size(), env_->trace().size());
  for (std::size_t i = 0; i < trace_a.size(); ++i)
    EXPECT_EQ(trace_a[i].tip_mm, env_->trace()[i].tip_mm);
  const EpisodeResult c = run(*learner, Database{}, target_, 78);
  EXPECT_NE(a.deviation_mm, c.deviation_mm);
}

// Integration: the strategies reach seeded targets; learning turns cold episodes into hits, and
// the learned table then drives the real-time mode alone.
TEST_F(StrategyTest, LearningOverEpisodesTurnsColdIntoHits) {
  // six targets of six different keys (a cell averages every target in it: those with a key
  // of their own are hit exactly by their datum on the exact mock)
  std::vector<Vec3> targets;
  std::vector<Key> keys;
  Rng rng(episode_seed(5, 0));
  std::uniform_real_distribution<double> x(650, 850), y(-120, 120), z(500, 700);
  while (targets.size() < 6) {
    const double tx = x(rng), ty = y(rng), tz = z(rng);
    const Key k = start_key(Vec3(tx, ty, tz));
    if (std::find(keys.begin(), keys.end(), k) != keys.end()) continue;
    keys.push_back(k);
    targets.emplace_back(tx, ty, tz);
  }
  auto learner = test::make_learner("neighbour_spsa", kPaperSamples);
  Database db;
  // the paper's cold SPSA does not always converge (one of these six loses the target behind the
  // ball 41 times and gives up): the hits are checked where the cold episode learned
  std::vector<bool> learned(targets.size(), false);
  int episode = 0;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const EpisodeResult r = run(*learner, db, targets[i], episode_seed(9, episode++));
    EXPECT_NE(r.pattern, Pattern::Hit);
    for (const Sample& s : r.samples) db.add(s, episode);
    learned[i] = r.success;
  }
  EXPECT_GE(std::count(learned.begin(), learned.end(), true), 5);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    if (!learned[i]) continue;
    const EpisodeResult r = run(*learner, db, targets[i], episode_seed(9, episode++));
    EXPECT_EQ(r.pattern, Pattern::Hit);  // the mock is exact: the datum is right
    EXPECT_TRUE(r.success) << r.message;
    EXPECT_EQ(r.moves, 1);
  }
  auto realtime = test::make_learner("database_only", {{"stop_ball", 0.0}});
  for (std::size_t i = 0; i < targets.size(); ++i) {
    if (!learned[i]) continue;
    const EpisodeResult r = run(*realtime, db, targets[i]);
    EXPECT_EQ(r.pattern, Pattern::Hit);
    EXPECT_TRUE(r.success) << r.message;
    EXPECT_LT(r.tip_error_mm, 55);
  }
  // spsa alone on fresh targets
  auto spsa = test::make_learner("spsa");
  int ok = 0;
  for (int i = 0; i < 8; ++i) {
    const double tx = x(rng), ty = y(rng), tz = z(rng);
    ok += run(*spsa, Database{}, Vec3(tx, ty, tz), episode_seed(11, i)).success;
  }
  EXPECT_GE(ok, 7);
}

TEST_F(StrategyTest, DatabaseCorrectionsTakeTheAnswerFromWhereTheTipIs) {
  Vec3 deviation;
  const Database exact = learned(target_, &deviation);
  const Key key = start_key(target_);
  // the start cell's datum goes half way; the cell the cameras see there holds the rest
  const View half = half_way(deviation);
  ASSERT_TRUE(half.complete);
  ASSERT_NE(half.key, key);
  Database db;
  db.add(Sample{key, 0.5 * deviation, 10.0}, 1);
  db.add(Sample{half.key, 0.5 * deviation, 10.0}, 2);
  auto learner = test::make_learner("database_only", {{"db_corrections", std::int64_t{3}}});
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_EQ(r.pattern, Pattern::Hit);
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.db_moves, 2);
  EXPECT_EQ(r.moves, 2);
  EXPECT_TRUE(r.first_move.made);
  EXPECT_FALSE(r.first_move.success);  // half way is not there
  EXPECT_GT(r.first_move.tip_error_mm, r.tip_error_mm);
  ASSERT_EQ(env_->trace().size(), 3u);
  EXPECT_EQ(env_->trace()[1].action, "database");
  EXPECT_EQ(env_->trace()[2].action, "correction");
  EXPECT_LT((r.deviation_mm - deviation).norm(), 1e-6);
  // the paper's one move: stops half way
  auto once = test::make_learner("database_only", {{"db_corrections", std::int64_t{0}}});
  const EpisodeResult one = run(*once, db, target_);
  EXPECT_FALSE(one.success);
  EXPECT_EQ(one.moves, 1);
  // neighbour_spsa corrects the same way, needs no SPSA, and stores what the episode found
  auto spsa = test::make_learner("neighbour_spsa", {{"learn_visited", false}});
  const EpisodeResult learnt = run(*spsa, db, target_);
  EXPECT_TRUE(learnt.success) << learnt.message;
  EXPECT_EQ(learnt.moves, 2);
  ASSERT_EQ(learnt.samples.size(), 1u);
  EXPECT_EQ(learnt.samples[0].key, key);
  EXPECT_TRUE(learnt.samples[0].has_offsets);
}

TEST_F(StrategyTest, ACorrectionThatMakesItWorseIsUndone) {
  Vec3 deviation;
  learned(target_, &deviation);
  const Key key = start_key(target_);
  const View half = half_way(deviation);
  ASSERT_TRUE(half.complete);
  const double half_J = half.J;
  Database db;
  db.add(Sample{key, 0.5 * deviation, 10.0}, 1);
  db.add(Sample{half.key, -0.5 * deviation, 10.0}, 2);  // back toward home: worse
  auto learner = test::make_learner("database_only", {{"db_corrections", std::int64_t{3}}});
  const EpisodeResult r = run(*learner, db, target_);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.db_moves, 2);
  EXPECT_EQ(r.moves, 3);  // the correction and the way back
  EXPECT_EQ(env_->trace().back().action, "return");
  EXPECT_NEAR(r.final_J, half_J, 1e-6);
}

TEST_F(StrategyTest, TheEndConditionFollowsTheBallsImageSize) {
  robot_->home();
  robot_->scene()->set_target(target_);
  Environment env(*robot_, *vision_, rig_);
  const View& v = env.observe();
  ASSERT_TRUE(v.complete);
  const double r = v.obs.target_radius_sum_px();
  EXPECT_GT(r, 1.0);  // projected reports the silhouette's radius
  EXPECT_DOUBLE_EQ(stop_threshold(v, 50, 2.5), 2.5 * r);
  EXPECT_DOUBLE_EQ(stop_threshold(v, 50, 0), 50);  // the paper's fixed threshold
  View unknown = v;
  unknown.obs.cameras[1].target.radius_px = 0;  // a backend that cannot tell
  EXPECT_DOUBLE_EQ(stop_threshold(unknown, 50, 2.5), 50);
  // a factor so large that the start already meets it: done without a move
  auto lax = test::make_learner("spsa", {{"stop_ball", 1000.0}});
  const EpisodeResult done = run(*lax, Database{}, target_);
  EXPECT_TRUE(done.success);
  EXPECT_EQ(done.moves, 0);
  // and the fixed threshold of the paper's settings ignores the ball
  auto fixed = test::make_learner("spsa", {{"stop_ball", 0.0}, {"stop_J", 1.0}});
  const EpisodeResult never = run(*fixed, Database{}, target_);
  EXPECT_FALSE(never.success);
}

}  // namespace
}  // namespace calfree
