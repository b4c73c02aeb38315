// The calfree program end to end: plugin listing, config errors and exit status 2.
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using calfree::test::run;
using calfree::test::write_file;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

namespace {

const std::string kBin = CALFREE_BIN;
const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "cli";

TEST(Cli, PluginsJsonListsTheBuiltInPlugins) {
  const auto r = run(kBin + " plugins --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  bool mock = false;
  for (const auto& p : j) {
    for (const char* key : {"kind", "name", "version", "file"}) ASSERT_TRUE(p.contains(key));
    EXPECT_TRUE(std::filesystem::exists(p["file"].get<std::string>()));
    if (p["name"] == "mock") {
      mock = true;
      EXPECT_EQ(p["kind"], "robot");
      EXPECT_THAT(p["description"].get<std::string>(), HasSubstr("point robot"));
      // its keys, as the reference documents them
      bool home = false;
      for (const auto& k : p["schema"])
        if (k["key"] == "home_mm") {
          home = true;
          EXPECT_EQ(k["default"], nlohmann::json({450.0, 0.0, 600.0}));
          EXPECT_EQ(k["unit"], "mm");
          EXPECT_FALSE(k["required"].get<bool>());
        } else if (k["key"] == "noise_mm") {
          EXPECT_EQ(k["range"], "0 .. 100");  // as the reference prints it
          EXPECT_EQ(k["max"], 100.0);
          EXPECT_THAT(k["doc"].get<std::string>(), HasSubstr("noise"));
        }
      EXPECT_TRUE(home) << p.dump();
    }
  }
  EXPECT_TRUE(mock);
}

// One bad file on the plugin path does not stop every command: it is skipped with one warning
// line naming it and why; a config that names it fails with that reason (exit 2).
TEST(Cli, BadPluginOnThePathIsSkippedUnlessTheConfigNamesIt) {
  const std::string env = "CALFREE_PLUGIN_PATH=" BAD_PLUGIN_ROOT "/abi_version ";
  auto r = run(env + kBin + " plugins");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err,
              MatchesRegex(".*skipped plugin file .*calfree-badabi.so: ABI version 999[^\n]*\n"));
  EXPECT_THAT(r.out, HasSubstr("mock"));
  r = run(env + kBin + " check");  // the embedded config names only built-in plugins
  EXPECT_EQ(r.status, 0) << r.err;
  const auto f = write_file(kDir / "badabi.yaml", "robot:\n  plugin: badabi\n");
  r = run(env + kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, MatchesRegex(".*badabi.yaml:2:11: plugin 'badabi' cannot be used: "
                                  ".*calfree-badabi.so: ABI version 999.*"));
}

// Of two files claiming one name the one found later is blamed: a plugin on the path named like
// a built-in one is skipped with one warning (the built-in one stays listed); a config naming
// that name fails, with one error line after the warning.
TEST(Cli, APluginNamedLikeABuiltInOneIsTheOneSkipped) {
  const std::string env = "CALFREE_PLUGIN_PATH=" BAD_PLUGIN_ROOT "/builtin_name ";
  auto r = run(env + kBin + " plugins --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, MatchesRegex("\\[warning\\] skipped plugin file [^\n]*/builtin_name/"
                                  "calfree-fake_mock.so: plugin name 'mock' is already taken by "
                                  "[^\n]*/calfree-mock.so\n"));
  bool mock = false;
  for (const auto& p : nlohmann::json::parse(r.out))
    if (p["name"] == "mock") {
      mock = true;
      EXPECT_THAT(p["file"].get<std::string>(), Not(HasSubstr("fake_mock")));
    }
  EXPECT_TRUE(mock);
  const auto f = write_file(kDir / "twice_mock.yaml", "robot:\n  plugin: mock\n");
  r = run(env + kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, MatchesRegex("\\[warning\\] skipped plugin file [^\n]*\n"
                                  "[^\n]*twice_mock.yaml:2:11: plugin 'mock' cannot be used: "
                                  "[^\n]*/calfree-fake_mock.so: plugin name 'mock' is already "
                                  "taken by [^\n]*/calfree-mock.so\n"));
}

// --config: the plugins as that config finds them, its plugin_path included
TEST(Cli, PluginsWithAConfigListTheConfigsPluginPath) {
  const auto f = write_file(kDir / "with_path.yaml",
                            "plugin_path: " BAD_PLUGIN_ROOT "/throws\nrobot:\n  plugin: mock\n");
  auto r = run(kBin + " plugins --json --config " + f);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"name\": \"thrower\""));
  r = run(kBin + " plugins --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, Not(HasSubstr("\"name\": \"thrower\"")));
  r = run(kBin + " plugins --config " + f + " --plugin-path /tmp");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--config and --plugin-path exclude each other"));
}

TEST(Cli, CheckPrintsTheResolvedConfig) {
  const auto f = write_file(kDir / "ok.yaml", "robot:\n  plugin: mock\n  noise_mm: 1.5\n");
  const auto r = run(kBin + " check --config " + f + " --set robot.seed=9");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("noise_mm: 1.5"));
  EXPECT_THAT(r.out, HasSubstr("seed: 9"));
  EXPECT_THAT(r.out, HasSubstr("move_time_s: 0.5"));  // a default, filled in
}

TEST(Cli, CheckWarnsWhenTheTargetBoxIsOutOfReach) {
  // the default reaches every target from home in one move: no warning
  auto r = run(kBin + " check --session --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["warnings"].empty()) << r.out;
  // a single move shorter than the way to the box's far corners (515 mm from home)
  r = run(kBin + " check --session --json --set robot.max_move_mm=300");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("targets box reaches 515 mm from the home tip (450, 0, 600) mm, "
                               "beyond robot.max_move_mm (300 mm)"));
  EXPECT_EQ(nlohmann::json::parse(r.out)["warnings"].size(), 1u);
  // a box beyond the workspace: found without building the robot
  r = run(kBin + " check --json --set targets.max_mm=[1200,200,750]");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("reaches beyond robot.workspace"));
}

TEST(Cli, BadConfigGivesFileLineColumnAndExit2) {
  const auto f = write_file(kDir / "bad.yaml", "robot:\n  plugin: mock\n  noise_mm: lots\n");
  const auto r = run(kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, MatchesRegex(".*bad.yaml:3:13: robot.noise_mm: expected a number, got "
                                  "'lots'\n"));
}

TEST(Cli, WrongKindAndUnknownPluginInConfig) {
  const auto f =
      write_file(kDir / "kind.yaml", "robot:\n  plugin: mock\nvision:\n  plugin: mock\n");
  auto r = run(kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("kind.yaml:4:11: plugin 'mock' is a robot plugin, not a vision"));
  const auto g = write_file(kDir / "name.yaml", "robot:\n  plugin: pa11\n");
  r = run(kBin + " check --config " + g);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("name.yaml:2:11: no robot plugin named 'pa11' (available: "));
}

TEST(Cli, FactoryErrorStopsBeforeAnythingMoves) {
  const auto f = write_file(kDir / "throw.yaml", "robot:\n  plugin: thrower\n");
  const auto r = run("CALFREE_PLUGIN_PATH=" BAD_PLUGIN_ROOT "/throws " + kBin +
                     " move --by 10,0,0 --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, MatchesRegex(".*calfree-thrower.so: plugin 'thrower': factory failed: .*\n"));
}

TEST(Cli, UnknownSectionAndBadArguments) {
  const auto f = write_file(kDir / "sect.yaml", "robto:\n  plugin: mock\n");
  auto r = run(kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("sect.yaml:1:1: unknown section 'robto'"));
  r = run(kBin + " move --by 1,2 --set robot.plugin=mock");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--by: expected three numbers X,Y,Z in mm, got '1,2'"));
  r = run(kBin + " frobnicate");
  EXPECT_EQ(r.status, 2);
}

// Plain check runs each plugin's own validation (its validate hook), which makes nothing: a
// constraint across keys fails check as it would fail the job, with the same line; a plugin
// whose constructor fails passes plain check and fails only --session, which makes it.
TEST(Cli, CheckRunsEveryPluginsOwnValidation) {
  const std::string head = "plugin_path: " BAD_PLUGIN_ROOT
                           "/checked\nrobot:\n  plugin: mock\nvision:\n  plugin: projected\n";
  const auto bad = write_file(kDir / "checked_bad.yaml",
                              head +
                                  "learner:\n  plugin: checked_learner\n  step_mm: 3\n"
                                  "  c_mm: 5\n");
  auto r = run(kBin + " check --config " + bad);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err,
              MatchesRegex(".*checked_bad.yaml:9:9: learner.c_mm: must be below step_mm "
                           "\\[plugin 'checked_learner', .*calfree-checked_learner.so\\]\n"));
  const auto job = run(kBin + " reach --db " + (kDir / "checked.db").string() + " --config " + bad);
  EXPECT_EQ(job.status, 2);
  EXPECT_EQ(job.err, r.err);
  EXPECT_FALSE(std::filesystem::exists(kDir / "checked.db"));
  // a built-in plugin's constraint and an engine section's, found without building anything
  r = run(kBin + " check --set robot.plugin=mock --set robot.workspace.max_mm=[1100,600,50]");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, MatchesRegex("--set robot.workspace.max_mm: robot.workspace.max_mm: must be "
                                  "above workspace.min_mm on every axis \\[plugin 'mock', "
                                  "[^\n]*calfree-mock.so\\]\n"));
  r = run(kBin + " check --set robot.plugin=mock --set targets.max_mm=[0,0,0]");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "--set targets.max_mm: targets.max_mm: must not be below min_mm on any axis\n");
  // validate passes and the constructor would fail: plain check constructs nothing
  const auto ctor =
      write_file(kDir / "checked_ctor.yaml", head +
                                                 "learner:\n  plugin: checked_learner\n"
                                                 "  construct_fails: true\n");
  r = run(kBin + " check --config " + ctor);
  EXPECT_EQ(r.status, 0) << r.err;
  r = run(kBin + " check --session --config " + ctor);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("plugin 'checked_learner': factory failed: constructed"));
}

// Every error of a file at once, in file order, one line each as it would read alone; past
// twenty, "and N more".
TEST(Cli, CheckReportsEveryConfigErrorAtOnce) {
  const auto f = write_file(kDir / "many.yaml",
                            "robot:\n"
                            "  plugin: mock\n"
                            "  noise_mm: lots\n"
                            "  sped_mm_s: 5\n"
                            "vision:\n"
                            "  plugin: nosuch\n"
                            "targets:\n"
                            "  max_mm: [1, 2]\n"
                            "robto: 1\n");
  auto r = run(kBin + " check --config " + f);
  EXPECT_EQ(r.status, 2);
  const std::string file = f;
  EXPECT_THAT(r.err,
              MatchesRegex(file + ":3:13: robot.noise_mm: expected a number, got 'lots'\n" + file +
                           ":4:14: robot: unknown key 'sped_mm_s' \\(did you mean "
                           "'speed_mm_s'\\?\\)\n" +
                           file +
                           ":6:11: no vision plugin named 'nosuch' \\(available: "
                           "[^\n]*\\)\n" +
                           file +
                           ":8:11: targets.max_mm: expected \\[x, y, z\\] \\(3 "
                           "numbers\\), got 2\n" +
                           file + ":9:1: unknown section 'robto' \\(known: [^\n]*\\)\n"));
  std::string yaml = "robot:\n  plugin: mock\n";
  for (int i = 0; i < 25; ++i) yaml += "  key" + std::to_string(i) + ": 1\n";
  r = run(kBin + " check --config " + write_file(kDir / "many_keys.yaml", yaml));
  EXPECT_EQ(r.status, 2);
  std::vector<std::string> lines;
  std::stringstream err(r.err);
  for (std::string line; std::getline(err, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 21u) << r.err;
  for (int i = 0; i < 20; ++i)
    EXPECT_THAT(lines[i],
                MatchesRegex(".*many_keys.yaml:" + std::to_string(i + 3) +
                             ":[0-9]+: robot: unknown key 'key" + std::to_string(i) + "'.*"));
  EXPECT_EQ(lines[20], "and 5 more");
}

TEST(Cli, MoveMovesTheMockRobot) {
  const auto f = write_file(kDir / "move.yaml", "robot:\n  plugin: mock\n");
  const auto r = run(kBin + " move --json --by 10,-5,2.5 --config " + f);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "reached");
  EXPECT_DOUBLE_EQ(j["tip_mm"][0].get<double>(), 460);
  EXPECT_DOUBLE_EQ(j["tip_mm"][1].get<double>(), -5);
  EXPECT_DOUBLE_EQ(j["tip_mm"][2].get<double>(), 602.5);
}

}  // namespace
