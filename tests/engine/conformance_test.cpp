// calfree conformance (issue 19): a backend that keeps its kind's contract passes every check
// (exit 0); a plugin that breaks it fails, and the line names the check and what was wrong
// (exit 1): faulty_robot reporting a NaN tip, faulty_vision reporting a visible target outside
// the image (tests/engine/bad_plugins); bad input exits 2. The plugins are given as files, off
// every plugin path, as calfree_add_conformance_test() gives an author's. The passing runs of
// every in-tree backend are the calfree.conformance.* tests (tests/engine/CMakeLists.txt).
#include <support/files.hpp>
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <vector>

namespace {

using calfree::test::Result;
using calfree::test::run_for;
using ::testing::HasSubstr;

const std::string kBin = CALFREE_BIN;
const std::string kFaultyRobot = std::string(BAD_PLUGIN_ROOT) + "/faulty/calfree-faulty_robot.so";
const std::string kFaultyVision = std::string(BAD_PLUGIN_ROOT) + "/faulty/calfree-faulty_vision.so";
constexpr double kTimeout = 120;

class ConformanceCommand : public calfree::test::TempDirTest {
 protected:
  Result conformance(std::vector<std::string> args) {
    args.insert(args.begin(), {kBin, "conformance"});
    return run_for(args, dir_, kTimeout);
  }
};

std::string describe(const Result& r) {
  return "exit " + std::to_string(r.status) + (r.timed_out ? " (killed: it hung)" : "") +
         "\nstdout:\n" + r.out + "\nstderr:\n" + r.err;
}

TEST_F(ConformanceCommand, HealthyRobotFilePassesEveryRobotCheck) {
  // the healthy faulty_robot, from a file on no plugin path, as JSON
  const Result r = conformance({kFaultyRobot, "--json"});
  ASSERT_EQ(r.status, 0) << describe(r);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["plugin"], "faulty_robot");
  EXPECT_EQ(j["kind"], "robot");
  EXPECT_EQ(j["passed"], true);
  std::set<std::string> names;
  for (const auto& c : j["checks"]) {
    EXPECT_TRUE(c["passed"].get<bool>()) << c.dump();
    names.insert(c["name"].get<std::string>());
  }
  EXPECT_EQ(names, (std::set<std::string>{"robot.home", "robot.state", "robot.move_by",
                                          "robot.advance_zero", "robot.advance_nan",
                                          "robot.advance", "robot.set_goal", "robot.stop"}));
}

// A device with dead time: a streamed goal starts the tip only 20 ms of robot time later, moving
// all the while, as a serial arm does (stop 31's CI failed calfree.conformance.serial when the
// loaded machine kept `calfree twin` from moving the tip within the check's first 10 ms).
TEST_F(ConformanceCommand, RobotWithDeadTimeBeforeAStreamedGoalPassesSetGoal) {
  const Result r = conformance({kFaultyRobot, "--set", "robot.goal_delay_s=0.02"});
  EXPECT_EQ(r.status, 0) << describe(r);
  EXPECT_THAT(r.out, HasSubstr("pass robot.set_goal"));
}

TEST_F(ConformanceCommand, RobotWhoseTipBecomesNaNFailsNamingTheCheck) {
  const Result r =
      conformance({kFaultyRobot, "--set", "robot.failure=nan", "--set", "robot.fail_at_move=1"});
  ASSERT_EQ(r.status, 1) << describe(r);
  EXPECT_THAT(r.out, HasSubstr("FAIL robot.move_by: "));
  EXPECT_THAT(r.out, HasSubstr("finite"));
  EXPECT_THAT(r.out, HasSubstr("pass robot.home"));
  EXPECT_THAT(r.out, HasSubstr("checks failed"));
}

TEST_F(ConformanceCommand, VisionWithAVisibleMarkerOutsideTheImageFailsNamingTheCheck) {
  const Result r =
      conformance({kFaultyVision, "--set", "robot.plugin=mock", "--set",
                   "vision.failure=out_of_range", "--set", "vision.fail_at_observation=2"});
  ASSERT_EQ(r.status, 1) << describe(r);
  // the SDK refuses the observation itself (Vision::observe), before the sightings check sees it
  EXPECT_THAT(r.out, HasSubstr("FAIL vision.observe: observation 2: vision plugin returned the "
                               "target of camera B at (1000000, -1000000) px, outside the 320 x "
                               "240 image"));
  EXPECT_THAT(r.out, HasSubstr("pass vision.time"));
}

TEST_F(ConformanceCommand, HealthyVisionFilePassesOnTheMock) {
  const Result r = conformance({kFaultyVision, "--set", "robot.plugin=mock"});
  ASSERT_EQ(r.status, 0) << describe(r);
  for (const char* check :
       {"vision.observe", "vision.sightings", "vision.time", "vision.tip_in_scene"})
    EXPECT_THAT(r.out, HasSubstr(std::string("pass ") + check));
}

TEST_F(ConformanceCommand, BadInputExits2) {
  Result r = conformance({"no_such_plugin"});
  EXPECT_EQ(r.status, 2) << describe(r);
  EXPECT_THAT(r.err, HasSubstr("no plugin 'no_such_plugin'"));
  r = conformance({"/no/such/calfree-x.so"});
  EXPECT_EQ(r.status, 2) << describe(r);
  EXPECT_THAT(r.err, HasSubstr("no plugin file /no/such/calfree-x.so"));
  r = conformance({std::string(BAD_PLUGIN_ROOT) + "/not_shared/calfree-text.so"});
  EXPECT_EQ(r.status, 2) << describe(r);
  r = conformance({"mock", "--set", "robot.no_such_key=1"});
  EXPECT_EQ(r.status, 2) << describe(r);
  EXPECT_THAT(r.err, HasSubstr("no_such_key"));
  r = conformance({});
  EXPECT_EQ(r.status, 2) << describe(r);
}

}  // namespace
