// The Learner contract the SDK enforces for every learner: run() hands on the result only when
// its numbers are finite where the engine needs them (NaN where it allows "unknown"), its counts
// add up, and every sample is one the database can take: finite numbers and a key an image of
// the Environment's grid can produce. The capabilities likewise: a DatabaseReacher learns nothing
// and keeps to its moves, a StreamingOptimiser hands the loop only finite goals.
#include <gtest/gtest.h>
#include <calfree/learner.hpp>

#include <optional>
#include <stdexcept>

#include "plugin_fault.hpp"

namespace calfree {
namespace {

using test::kInf;
using test::kNaN;
using test::plugin_fault;

class StillRobot final : public Robot {
 protected:
  RobotState do_state() override { return {}; }
  MoveResult do_move_by(const Vec3&) override { return {}; }
  void do_set_goal(const Vec3&) override {}
  void do_advance(double) override {}
  MoveResult do_home() override { return {}; }
  void do_stop() override {}
};

class BlindVision final : public Vision {
 public:
  BlindVision() : Vision(CameraRig{}) {}

 protected:
  Observation do_observe() override { return {}; }
};

// A learner that returns what the test sets: one sound sample, at first.
class Scripted final : public Learner {
 public:
  Scripted() {
    reported.pattern = Pattern::Neighbour;
    reported.success = true;
    reported.final_J = 3.5;
    reported.deviation_mm = Vec3(10, -20, 5);
    reported.db_moves = 2;
    reported.db_moves_limited = 1;
    reported.samples.push_back(
        Sample{Key{3, -2, 4, -1}, Vec3(10, -20, 5), 3.5, Vec4(60, -40, 70, -20), true});
  }
  EpisodeResult reported;

 protected:
  EpisodeResult do_run(Environment&, const Database&, Rng&) override { return reported; }
};

// The learner's result through the SDK on a 13 x 20 grid, or its PluginFault's message.
struct Harness {
  StillRobot robot;
  BlindVision vision;
  CameraRig rig;  // the 13 x 20 grid
  Environment env{robot, vision, rig};
  Database db{rig.grid};
  Rng rng{1};
  Scripted learner;
  std::string fault() {
    return plugin_fault(PluginKind::Learner, [&] { learner.run(env, db, rng); });
  }
};

TEST(LearnerContract, ASoundResultPassesAsItIs) {
  Harness h;
  EXPECT_EQ(h.learner.run(h.env, h.db, h.rng).samples.size(), 1u);
  // what a learner may not know: NaN
  h.learner.reported.final_J = kNaN;
  h.learner.reported.tip_error_mm = kNaN;
  h.learner.reported.first_move.J = kNaN;
  // offsets a sample does not claim to have are not read
  h.learner.reported.samples[0].has_offsets = false;
  h.learner.reported.samples[0].offsets_px = Vec4::Constant(kNaN);
  EXPECT_EQ(h.fault(), "");
  h.learner.reported = EpisodeResult{};  // the default result is sound
  EXPECT_EQ(h.fault(), "");
}

TEST(LearnerContract, AResultWithNonFiniteNumbersOrBadCountsIsAPluginFault) {
  Harness h;
  EpisodeResult& r = h.learner.reported;
  r.deviation_mm = Vec3(kNaN, 0, 0);
  EXPECT_EQ(h.fault(), "learner plugin returned the deviation (nan, 0, 0) mm, not finite");
  r.deviation_mm = Vec3::Zero();
  r.final_J = kInf;
  EXPECT_EQ(h.fault(),
            "learner plugin returned final_J inf, neither a finite number >= 0 nor NaN (unknown)");
  r.final_J = 1;
  r.tip_error_mm = -1;
  EXPECT_EQ(h.fault(),
            "learner plugin returned tip_error_mm -1, neither a finite number >= 0 nor NaN "
            "(unknown)");
  r.tip_error_mm = 2;
  r.first_move.J = -kInf;
  EXPECT_NE(h.fault(), "");
  r.first_move.J = 4;
  r.first_move.tip_error_mm = kInf;
  EXPECT_NE(h.fault(), "");
  r.first_move.tip_error_mm = kNaN;
  r.db_moves_limited = 3;  // of 2
  EXPECT_EQ(h.fault(),
            "learner plugin returned db_moves 2 and db_moves_limited 3: counts are >= 0 and the "
            "limited ones at most db_moves");
  r.db_moves_limited = 0;
  r.db_moves = -1;
  EXPECT_NE(h.fault(), "");
  r.db_moves = 0;
  r.pattern = static_cast<Pattern>(9);
  EXPECT_EQ(h.fault(), "learner plugin returned pattern 9, which no Pattern names");
  r.pattern = Pattern::Hit;
  EXPECT_EQ(h.fault(), "");
}

TEST(LearnerContract, ASampleTheDatabaseCannotTakeIsAPluginFault) {
  Harness h;
  Sample& s = h.learner.reported.samples[0];
  s.deviation_mm = Vec3(0, kInf, 0);
  EXPECT_EQ(h.fault(),
            "learner plugin returned sample 0 with the deviation (0, inf, 0) mm, not finite");
  s.deviation_mm = Vec3::Zero();
  s.final_J = kNaN;
  EXPECT_EQ(h.fault(), "learner plugin returned sample 0 with final_J nan px, not a finite J >= 0");
  s.final_J = -0.5;
  EXPECT_NE(h.fault(), "");
  s.final_J = 0;
  s.offsets_px = Vec4(0, 0, kNaN, 0);
  EXPECT_EQ(h.fault(), "learner plugin returned sample 0 with offsets_px that are not finite");
  s.offsets_px = Vec4::Zero();
  // a key is the target's cell relative to the tip's: at most an image (20 x 13 cells) away
  s.key = Key{20, -13, -20, 13};
  EXPECT_EQ(h.fault(), "");
  for (const Key& k : {Key{21, 0, 0, 0}, Key{0, -14, 0, 0}, Key{0, 0, -21, 0}, Key{0, 0, 0, 14}}) {
    s.key = k;
    EXPECT_NE(h.fault(), "") << k.ax << " " << k.ay << " " << k.bx << " " << k.by;
  }
  s.key = Key{0, 99, 0, 0};
  EXPECT_EQ(h.fault(),
            "learner plugin returned sample 0 with the key (0, 99, 0, 0), which no image of a 13 x "
            "20 grid gives");
}

// A learner with both capabilities, each returning what the test sets.
class Capable final : public Learner, public DatabaseReacher, public StreamingOptimiser {
 public:
  EpisodeResult reached;
  Vec3 goal = Vec3(1, 2, 3);
  bool streams = true;

 protected:
  EpisodeResult do_run(Environment&, const Database&, Rng&) override { return {}; }
  EpisodeResult do_reach(Environment&, const Database&, int) override { return reached; }
  DatabaseReacher* do_database_reacher() override { return this; }
  bool do_busy() const override { return true; }
  Vec3 do_start(const Vec3&, double, double) override { return goal; }
  std::optional<Vec3> do_step(const Vec3&, double, double) override {
    return streams ? std::optional<Vec3>(goal) : std::nullopt;
  }
};

TEST(LearnerContract, ALearnerHasNoCapabilityUnlessItHandsItOut) {
  Scripted plain;
  EXPECT_EQ(plain.database_reacher(), nullptr);
  EXPECT_EQ(plain.streaming_optimiser(1, 0.3), nullptr);
  Capable capable;
  EXPECT_EQ(capable.database_reacher(), static_cast<DatabaseReacher*>(&capable));
}

TEST(LearnerContract, ReachingFromTheDatabaseLearnsNothingAndKeepsToItsMoves) {
  Harness h;
  Capable c;
  auto fault = [&](int max_moves) {
    return plugin_fault(PluginKind::Learner, [&] { c.reach(h.env, h.db, max_moves); });
  };
  c.reached.pattern = Pattern::Hit;
  c.reached.db_moves = 2;
  EXPECT_EQ(fault(2), "");
  EXPECT_EQ(fault(1),
            "learner plugin DatabaseReacher::reach made 2 database moves, more than the 1 asked "
            "for");
  c.reached.samples.push_back(Sample{Key{}, Vec3::Zero(), 1, Vec4::Zero(), true});
  EXPECT_EQ(fault(4),
            "learner plugin DatabaseReacher::reach returned 1 samples: reaching from the database "
            "learns nothing");
  c.reached.samples.clear();
  c.reached.final_J = -1;  // the result is checked like run()'s
  EXPECT_NE(fault(4), "");
  EXPECT_THROW(c.reach(h.env, h.db, 0), std::invalid_argument);
}

TEST(LearnerContract, AStreamingOptimiserHandsOnlyFiniteGoals) {
  Capable c;
  EXPECT_EQ(c.start(Vec3::Zero(), 10, 0), Vec3(1, 2, 3));
  EXPECT_EQ(c.step(Vec3::Zero(), kNaN, 0.01), Vec3(1, 2, 3));  // NaN J in: an incomplete view
  c.streams = false;
  EXPECT_EQ(c.step(Vec3::Zero(), 10, 0.02), std::nullopt);
  c.streams = true;
  c.goal = Vec3(0, kNaN, 0);
  EXPECT_EQ(plugin_fault(PluginKind::Learner, [&] { c.start(Vec3::Zero(), 10, 0); }),
            "learner plugin StreamingOptimiser::start returned the goal (0, nan, 0) mm, not "
            "finite");
  c.goal = Vec3(kInf, 0, 0);
  EXPECT_EQ(plugin_fault(PluginKind::Learner, [&] { c.step(Vec3::Zero(), 10, 0); }),
            "learner plugin StreamingOptimiser::step returned the goal (inf, 0, 0) mm, not finite");
}

}  // namespace
}  // namespace calfree
