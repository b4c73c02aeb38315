// Bad input through the calfree program, for the rows of docs/bad-input.md that no other test
// covers: configs that are not configs, non-finite numbers, arguments out of range, --resume
// without a run, a serial port or a camera source that is not there. Each exits with 2 and one
// precise line, and leaves no file behind.
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using calfree::test::Result;
using calfree::test::run_for;
using calfree::test::write_file;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;

const std::string kBin = CALFREE_BIN;

// The mock robot and the projected cameras: sessions in milliseconds.
const std::vector<std::string> kFast = {"--set", "robot.plugin=mock", "--set",
                                        "vision.plugin=projected"};

class BadInput : public calfree::test::TempDirTest {
 protected:
  Result program(std::vector<std::string> args, const std::vector<std::string>& extra = {}) {
    args.insert(args.begin(), kBin);
    args.insert(args.end(), extra.begin(), extra.end());
    return run_for(args, dir_, 120);
  }
  // Exit 2 with `message` on stderr, one line.
  void expect_refused(const Result& r, const std::string& message) {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(message));
    EXPECT_EQ(r.out, "");
  }
};

TEST_F(BadInput, ConfigThatIsNotAMap) {
  const auto f = write_file(dir_ / "list.yaml", "- robot\n- vision\n");
  expect_refused(program({"check", "-c", f}), "list.yaml:1:1: a config must be a map of sections");
}

TEST_F(BadInput, ConfigThatIsBinaryBytes) {
  const std::string bytes = calfree::test::read_text(kBin).substr(0, 300);  // an ELF header
  const auto f = write_file(dir_ / "elf.yaml", bytes);
  const Result r = program({"check", "-c", f});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, ContainsRegex("elf.yaml:[0-9]+:[0-9]+: YAML error"));
}

TEST_F(BadInput, MissingConfigFile) {
  expect_refused(program({"check", "-c", path("nope.yaml")}), "nope.yaml: cannot open config");
}

TEST_F(BadInput, EmptyConfigNamesTheMissingSection) {
  const auto f = write_file(dir_ / "empty.yaml", "");
  // valid as far as it goes: every engine section at its defaults
  const Result r = program({"check", "-c", f});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("empty.yaml (valid; database fingerprint cameras-"));
  // a command that needs a plugin names the section it lacks
  expect_refused(program({"move", "-c", f, "--by", "1,0,0"}),
                 "empty.yaml: missing required section 'robot' (with its `plugin: NAME`)");
  expect_refused(program({"reach", "-c", f, "--db", path("r.db")}),
                 "empty.yaml: missing required section 'robot' (with its `plugin: NAME`)");
  // robot and vision there: the learner is named
  const auto g =
      write_file(dir_ / "nolearner.yaml", "robot: {plugin: mock}\nvision: {plugin: projected}\n");
  expect_refused(program({"reach", "-c", g, "--db", path("r.db")}),
                 "nolearner.yaml: missing required section 'learner' (with its `plugin: NAME`)");
  EXPECT_FALSE(std::filesystem::exists(path("r.db")));
}

// --set SECTION.plugin=OTHER drops the keys the file set for the old plugin (they may not exist
// in the new one): the user is told which, on stderr, and the run goes on.
TEST_F(BadInput, SwitchingAPluginWithSetNamesTheKeysItDrops) {
  const auto f =
      write_file(dir_ / "learner.yaml",
                 "robot: {plugin: mock}\nvision: {plugin: projected}\n"
                 "learner:\n  plugin: neighbour_spsa\n  stop_J: 12\n  learn_hits: true\n");
  const Result r = program({"check", "-c", f, "--set", "learner.plugin=database_only"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--set learner.plugin=database_only: the keys set for plugin "
                               "'neighbour_spsa' are dropped (learner.learn_hits, learner.stop_J); "
                               "set the ones plugin 'database_only' has again with --set"));
  // the same plugin again drops nothing and says nothing
  const Result same = program({"check", "-c", f, "--set", "learner.plugin=neighbour_spsa"});
  EXPECT_EQ(same.status, 0) << same.err;
  EXPECT_THAT(same.err, Not(HasSubstr("dropped")));
}

TEST_F(BadInput, NonFiniteNumbersInTheConfig) {
  expect_refused(program({"check", "--set", "robot.plugin=mock", "--set", "robot.noise_mm=.nan"}),
                 "--set robot.noise_mm: robot.noise_mm: expected a number, got '.nan'");
  expect_refused(program({"check", "--set", "robot.plugin=mock", "--set", "robot.noise_mm=.inf"}),
                 "robot.noise_mm: value inf out of range [0, 100] mm");
  const auto f =
      write_file(dir_ / "nan.yaml", "robot:\n  plugin: mock\n  home_mm: [450, .nan, 600]\n");
  expect_refused(program({"check", "-c", f}), "nan.yaml:3:12: robot.home_mm: ");
}

TEST_F(BadInput, CountsAndThreadsOutOfRange) {
  Result r = program({"pretrain", "-n", "0", "--no-report"});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--episodes: Value 0 not in range 1 to "));
  EXPECT_LT(r.err.size(), 200u) << "one short line, not DBL_MAX in full";
  r = program({"track", "-d", "0", "--no-report"});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--duration: Value 0 not in range 0.01"));
  EXPECT_LT(r.err.size(), 200u);
  r = program({"pretrain", "--threads", "-1", "--no-report"});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--threads: Value -1 not in range"));
  r = program({"--log-level", "loud", "plugins"});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--log-level: loud not in {trace,debug,info,warn,error,off}"));
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

TEST_F(BadInput, NonFiniteTargetAndMove) {
  expect_refused(program({"reach", "--target", "nan,0,0", "--db", path("r.db")}, kFast),
                 "calfree: --target: expected three numbers X,Y,Z in mm, got 'nan,0,0'");
  expect_refused(program({"move", "--by", "inf,0,0"}, kFast),
                 "calfree: --by: expected three numbers X,Y,Z in mm, got 'inf,0,0'");
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

TEST_F(BadInput, ResumeWithoutADatabaseLeavesNoFile) {
  expect_refused(program({"pretrain", "--resume", "--no-report", "--db", path("none.db")}, kFast),
                 "none.db: --resume: no such database file");
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

TEST_F(BadInput, ResumeOfAnotherRun) {
  // a file that reach learnt into: no pretraining run to finish
  ASSERT_EQ(program({"reach", "--target", "700,50,650", "--db", path("r.db")}, kFast).status, 0);
  expect_refused(program({"pretrain", "--resume", "--no-report", "--db", path("r.db")}, kFast),
                 "r.db: --resume: the database records no pretraining run");
  // a run of 20 episodes resumed as one of 30
  ASSERT_EQ(program({"pretrain", "-n", "20", "--no-report", "--db", path("p.db")}, kFast).status,
            0);
  expect_refused(
      program({"pretrain", "--resume", "-n", "30", "--no-report", "--db", path("p.db")}, kFast),
      "p.db: --resume: the run was for 20 episodes, not 30");
}

TEST_F(BadInput, DatabaseOfAnotherCameraRig) {
  ASSERT_EQ(program({"reach", "--target", "700,50,650", "--db", path("r.db")}, kFast).status, 0);
  const std::string before = calfree::test::read_text(path("r.db"));
  const Result r = program(
      {"reach", "--target", "700,50,650", "--db", path("r.db"), "--set", "cameras.a.fov_deg=50"},
      kFast);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, ContainsRegex("r.db: .*fingerprint"));
  EXPECT_EQ(calfree::test::read_text(path("r.db")), before);
}

TEST_F(BadInput, EvalWithoutADatabase) {
  expect_refused(program({"eval", "--db", path("none.db")}, kFast),
                 "none.db: no such database file");
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

TEST_F(BadInput, SerialPortThatIsNotThere) {
  expect_refused(program({"move", "--by", "1,0,0", "--set", "robot.plugin=serial", "--set",
                          "robot.port=" + path("ttyNONE")}),
                 "plugin 'serial': factory failed: serial: cannot open " + path("ttyNONE") +
                     ": No such file or directory");
}

TEST_F(BadInput, SerialPortThatIsAPlainFile) {
  const auto f = write_file(dir_ / "notatty", "hello\n");
  expect_refused(program({"move", "--by", "1,0,0", "--set", "robot.plugin=serial", "--set",
                          "robot.port=" + f}),
                 "serial: " + f + " is not a terminal");
  EXPECT_EQ(calfree::test::read_text(f), "hello\n");  // nothing written to it
}

TEST_F(BadInput, CameraSourceThatIsNotThere) {
  expect_refused(program({"reach", "--db", path("r.db"), "--set", "robot.plugin=mock", "--set",
                          "vision.plugin=captured", "--set",
                          "vision.sources=[" + path("a.avi") + "," + path("b.avi") + "]"}),
                 "vision 'captured': camera A source '" + path("a.avi") +
                     "' (video file): cannot open: no "
                     "such file");
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

// Every output path is checked before the first move or the first write: a path the command
// cannot write fails it at once, with no database made and nothing else left behind.
TEST_F(BadInput, OutputPathsAreCheckedBeforeTheFirstMove) {
  const std::string db = path("r.db");
  expect_refused(program({"reach", "--trace", path("no/such/x.csv"), "--db", db}, kFast),
                 "calfree: --trace: cannot write " + path("no/such/x.csv"));
  expect_refused(program({"reach", "--trace", dir_.string(), "--db", db}, kFast),
                 "calfree: --trace: " + dir_.string() + " is a folder");
  // /proc takes no new folder, even from root
  expect_refused(
      program({"pretrain", "-n", "5", "--report", "/proc/calfree-report", "--db", db}, kFast),
      "calfree: --report: cannot make the folder /proc/calfree-report");
  expect_refused(
      program({"pretrain", "-n", "5", "--set", "report.dir=/proc/calfree-report", "--db", db},
              kFast),
      "calfree: report.dir: cannot make the folder /proc/calfree-report");
  for (const char* option : {"--report", "--save-frames", "--record"})
    expect_refused(program({"track", "-d", "1", option, "/proc/calfree-out", "--db", db}, kFast),
                   std::string("calfree: ") + option + ": cannot make the folder");
  EXPECT_TRUE(fs::is_empty(dir_)) << "a refused command left a file";
}

}  // namespace
