// Plugins that fail mid-episode (issue 8), through the calfree program: the test-only
// faulty_robot and faulty_vision (tests/engine/bad_plugins) throw, report NaN positions or
// out-of-image pixels, or lose their device, at chosen moves / observations, under
// `calfree pretrain`, `reach` and `track`.
//
// The rule (engine/src/episode.cpp):
//   - a plain exception or garbage from a plugin ends that episode: pretraining counts it as
//     `failed` and goes on, reach exits 1 with the reason; nothing of it reaches the database;
//   - a BackendError (the device is gone) stops the job: exit 1 with the reason, every episode
//     before it committed;
//   - track has no episodes: any plugin failure ends the run, exit 1 with the reason.
#include <calfree/learning/database_file.hpp>
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

namespace {

using calfree::test::Result;
using calfree::test::run_for;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kBin = CALFREE_BIN;
const std::string kFaultyPlugins = std::string(BAD_PLUGIN_ROOT) + "/faulty";
constexpr double kTimeout = 120;
constexpr int kPretrainEpisodes = 120;

struct FaultKind {
  const char* name;
  const char* plugin;          // faulty_robot | faulty_vision
  const char* failure;         // the plugin's `failure` key
  bool device_gone;            // BackendError: the job stops
  const char* message;         // what the reason says (reach, track, pretrain at a device loss)
  bool track_goes_on = false;  // track: one garbage observation is a cycle without a key
};

const FaultKind kKinds[] = {
    {"RobotThrows", "faulty_robot", "throw", false, "faulty_robot: move "},
    {"RobotReportsNaN", "faulty_robot", "nan", false, "finite"},
    {"RobotDeviceGone", "faulty_robot", "backend", true, "faulty_robot: device gone at move "},
    {"VisionThrows", "faulty_vision", "throw", false, "faulty_vision: observation "},
    {"VisionReportsNaN", "faulty_vision", "nan", false,
     "vision plugin returned the tip of camera A at (nan, nan) px, outside the 320 x 240 image",
     true},
    {"VisionOutOfImage", "faulty_vision", "out_of_range", false,
     "vision plugin returned the target of camera B at (1000000, -1000000) px, outside the 320 x "
     "240 image",
     true},
    {"VisionDeviceGone", "faulty_vision", "backend", true,
     "faulty_vision: camera gone at observation "},
};

void PrintTo(const FaultKind& k, std::ostream* os) { *os << k.name; }

using Param = std::tuple<FaultKind, std::string>;  // the fault, the command

class PluginFault : public calfree::test::TempDirTest, public ::testing::WithParamInterface<Param> {
 protected:
  // sim.yaml's rig with the mock robot (or faulty_robot) and projected cameras (or
  // faulty_vision) failing first at `at` and then every `every` moves / observations
  std::string config(const FaultKind& k, int at, int every) {
    const std::string fault =
        std::string("failure: ") + k.failure +
        (k.plugin == std::string("faulty_robot") ? ", fail_at_move: " : ", fail_at_observation: ") +
        std::to_string(at) + ", fail_every: " + std::to_string(every);
    const bool robot = k.plugin == std::string("faulty_robot");
    return calfree::test::write_file(
        dir_ / "faulty.yaml",
        "include: " CALFREE_CONFIGS
        "/sim.yaml\n"
        "plugin_path: [" +
            kFaultyPlugins + "]\n" +
            "robot: {plugin: " + (robot ? "faulty_robot, " + fault : "mock") + "}\n" +
            "vision: {plugin: " + (robot ? "projected" : "faulty_vision, " + fault) + "}\n" +
            "pretrain: {vision: '', batch: 20}\n");
  }
  Result program(std::vector<std::string> args) {
    args.insert(args.begin(), kBin);
    return run_for(args, dir_, kTimeout);
  }
};

using PluginFactoryFault = PluginFault;

std::string describe(const Result& r) {
  return "exit " + std::to_string(r.status) + (r.timed_out ? " (killed: it hung)" : "") +
         "\nstdout:\n" + r.out + "\nstderr:\n" + r.err;
}

// The file is sound and every number in it finite: no NaN reached the database.
void expect_sound_and_finite(const std::string& path) {
  const calfree::DatabaseFile f = calfree::DatabaseFile::open_existing(path);
  EXPECT_NO_THROW(f.check_integrity());
  for (const auto& [key, cell] : f.load().sorted()) {
    EXPECT_TRUE(cell.mean_mm.allFinite() && cell.m2.allFinite() && std::isfinite(cell.best_J))
        << "cell (" << key.ax << ", " << key.ay << ", " << key.bx << ", " << key.by << ")";
    EXPECT_LE(std::abs(key.ax), 20);
    EXPECT_LE(std::abs(key.bx), 20);
    EXPECT_LE(std::abs(key.ay), 13);
    EXPECT_LE(std::abs(key.by), 13);
  }
}

TEST_P(PluginFault, EndsTheEpisodeOrStopsTheJobCleanly) {
  const auto& [kind, command] = GetParam();
  const std::string db = path("faulty.db");
  if (command == "pretrain") {
    // the first failure at the 30th move or observation (in the first episodes), then one every
    // 700: some episodes fail, most do not; the device is lost at the 1000th, some episodes on
    const std::string cfg = kind.device_gone ? config(kind, 1000, 0) : config(kind, 30, 700);
    const Result r = program({"pretrain", "-c", cfg, "-n", std::to_string(kPretrainEpisodes), "-t",
                              "1", "--no-report", "--json", "--db", db});
    ASSERT_FALSE(r.timed_out) << describe(r);
    const auto file = calfree::DatabaseFile::open_existing(db);
    const long long done = std::stoll(file.meta("episodes_done").value_or("-1"));
    if (kind.device_gone) {
      // the job stops at the episode that lost the device; the ones before it are committed
      EXPECT_EQ(r.status, 1) << describe(r);
      EXPECT_THAT(r.err, HasSubstr(std::string("calfree: device failure: ") + kind.message))
          << describe(r);
      // a lost camera or arm is a device failure, not a fault the robot reported
      EXPECT_THAT(r.err, Not(HasSubstr("robot fault"))) << describe(r);
      EXPECT_THAT(r.err, HasSubstr("pretraining stopped after " + std::to_string(done) +
                                   " episodes, all committed"))
          << describe(r);
      EXPECT_GT(done, 0);
      EXPECT_LT(done, kPretrainEpisodes);
      // nothing lost: the file is what a healthy run of exactly those episodes makes
      const std::string healthy = path("healthy.db");
      ASSERT_EQ(program({"pretrain", "-c", config(kind, 0, 0), "-n", std::to_string(done), "-t",
                         "1", "--no-report", "--db", healthy})
                    .status,
                0);
      EXPECT_EQ(program({"db", "export", db}).out, program({"db", "export", healthy}).out);
    } else {
      // the failed episodes are counted, the run goes on to the end and commits
      ASSERT_EQ(r.status, 0) << describe(r);
      const auto j = nlohmann::json::parse(r.out);
      EXPECT_EQ(j["episodes"], kPretrainEpisodes);
      EXPECT_GE(j["failed"].get<int>(), 1);
      EXPECT_LT(j["failed"].get<int>(), kPretrainEpisodes / 2);
      RecordProperty("failed", j["failed"].get<int>());
      EXPECT_EQ(done, kPretrainEpisodes);
      EXPECT_EQ(static_cast<long long>(file.cell_count()), j["cells"].get<long long>());
      EXPECT_GT(file.cell_count(), 20);
    }
    expect_sound_and_finite(db);
  } else if (command == "reach") {
    // the second move / third observation of the one episode fails
    const Result r =
        program({"reach", "-c", config(kind, kind.plugin == std::string("faulty_robot") ? 2 : 3, 0),
                 "--target", "700,50,650", "--db", db});
    ASSERT_FALSE(r.timed_out) << describe(r);
    EXPECT_EQ(r.status, 1) << describe(r);
    EXPECT_THAT(r.out, HasSubstr("not reached")) << describe(r);
    EXPECT_THAT(r.out, HasSubstr("; nothing learned")) << describe(r);
    EXPECT_THAT(r.out, HasSubstr(kind.message)) << describe(r);
    // nothing learned: no database file is made
    EXPECT_FALSE(std::filesystem::exists(db)) << describe(r);
  } else {
    // track: a database from a healthy run (same cameras, so the same fingerprint), then the
    // faulty plugin a few cycles into a 2 s run
    const std::string seed = calfree::test::write_file(
        dir_ / "seed.yaml", "include: " CALFREE_CONFIGS
                            "/sim.yaml\nrobot: {plugin: mock}\nvision: {plugin: projected}\n");
    ASSERT_EQ(program({"pretrain", "-c", seed, "-n", "300", "--no-report", "--db", db}).status, 0);
    const auto before = calfree::test::read_text(db);
    const Result r = program({"track", "-c", config(kind, 5, 0), "-d", "2", "--set",
                              "track.warmup_s=0", "--no-report", "--json", "--db", db});
    ASSERT_FALSE(r.timed_out) << describe(r);
    if (kind.track_goes_on) {
      // the tracking loop takes a garbage observation for a lost view in that cycle and goes on
      ASSERT_EQ(r.status, 0) << describe(r);
      const auto j = nlohmann::json::parse(r.out);
      EXPECT_EQ(j["cycles"], 200);
      EXPECT_GT(j["db_hit_rate"].get<double>(), 0.5) << r.out;  // it went on tracking
    } else {
      EXPECT_EQ(r.status, 1) << describe(r);
      EXPECT_THAT(r.err, HasSubstr(kind.message)) << describe(r);
    }
    EXPECT_EQ(calfree::test::read_text(db), before) << "track changed the database";
  }
}

// A plugin whose factory fails is found before the database is made or written: pretraining a
// new file leaves no file, and an existing one keeps its bytes (no run recorded).
TEST_F(PluginFactoryFault, LeavesNoDatabaseAndNoRunRecord) {
  const FaultKind kind{"RobotCannotStart", "faulty_robot", "construct", false, ""};
  const std::string cfg = config(kind, 0, 0);
  const std::string db = path("new.db");
  const Result r =
      program({"pretrain", "-c", cfg, "-n", "20", "-t", "1", "--no-report", "--db", db});
  EXPECT_NE(r.status, 0) << describe(r);
  EXPECT_THAT(r.err, HasSubstr("faulty_robot: cannot start (injected)")) << describe(r);
  EXPECT_FALSE(std::filesystem::exists(db)) << "a failed factory left a database file";

  // an existing database of the same rig (the fingerprint is the cameras', not the robot's),
  // pretrained by the same robot without the failure
  const std::string old = path("old.db");
  ASSERT_EQ(program({"pretrain", "-c", cfg, "-n", "1", "--set", "robot.failure=throw",
                     "--no-report", "--db", old})
                .status,
            0);
  const std::string before = calfree::test::read_text(old);
  EXPECT_NE(program({"pretrain", "-c", cfg, "-n", "20", "--no-report", "--db", old}).status, 0);
  EXPECT_EQ(calfree::test::read_text(old), before) << "the failed run changed the database";
}

INSTANTIATE_TEST_SUITE_P(EveryKindAndJob, PluginFault,
                         ::testing::Combine(::testing::ValuesIn(kKinds),
                                            ::testing::Values("pretrain", "reach", "track")),
                         [](const ::testing::TestParamInfo<Param>& i) {
                           return std::string(std::get<0>(i.param).name) + "_" +
                                  std::get<1>(i.param);
                         });

}  // namespace
