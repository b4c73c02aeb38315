// Config loading: includes, overrides, and every validation error with its FILE:LINE:COL.
#include <calfree/engine/config.hpp>
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

using calfree::ConfigError;
using calfree::engine::Config;
namespace param = calfree::param;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

namespace {

const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "config";

calfree::Schema schema() {
  return {param::number("speed_mm_s", 100, "mm/s", "speed", 1, 1000),
          param::integer("count", 3, "", "count", 0, 10),
          param::flag("enabled", true, "on"),
          param::text("mode", "clamp", "mode", {"clamp", "refuse"}),
          param::vec3("home_mm", {1, 2, 3}, "mm", "home"),
          param::number("limits.max_mm", 50, "mm", "largest move", 0, 500),
          param::required(param::text("port", "", "serial device"))};
}

// Each test writes into a folder of its own: ctest runs the tests of this file in parallel.
std::filesystem::path test_dir() {
  return kDir / ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

std::string error_of(const std::string& yaml, const std::vector<std::string>& sets = {}) {
  const auto file = calfree::test::write_file(test_dir() / "c.yaml", yaml);
  try {
    Config::load_file(file, sets).section("robot", schema(), {"plugin"});
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, ValidSectionFillsDefaults) {
  const auto file = calfree::test::write_file(test_dir() / "ok.yaml",
                                              "robot:\n  plugin: x\n  port: /dev/ttyS0\n");
  const auto p = Config::load_file(file).section("robot", schema(), {"plugin"});
  EXPECT_EQ(p.text("port"), "/dev/ttyS0");
  EXPECT_DOUBLE_EQ(p.number("speed_mm_s"), 100);
  EXPECT_EQ(p.integer("count"), 3);
  EXPECT_TRUE(p.flag("enabled"));
  EXPECT_EQ(p.vec3("home_mm"), calfree::Vec3(1, 2, 3));
  EXPECT_DOUBLE_EQ(p.number("limits.max_mm"), 50);
  EXPECT_EQ(p.where("speed_mm_s"), "default");
  EXPECT_THAT(p.where("port"), MatchesRegex(".*ok.yaml:3:9"));
}

TEST(Config, UnknownKeyHasLineColumnAndSuggestion) {
  EXPECT_THAT(error_of("robot:\n  port: a\n  sped_mm_s: 5\n"),
              MatchesRegex(".*c.yaml:3:14: robot: unknown key 'sped_mm_s' .did you mean "
                           "'speed_mm_s'.*"));
}

TEST(Config, WrongType) {
  EXPECT_THAT(error_of("robot:\n  port: a\n  speed_mm_s: fast\n"),
              MatchesRegex(".*c.yaml:3:15: robot.speed_mm_s: expected a number, got 'fast'"));
  EXPECT_THAT(error_of("robot:\n  port: a\n  count: 2.5\n"),
              MatchesRegex(".*c.yaml:3:10: robot.count: expected an integer, got '2.5'"));
  EXPECT_THAT(error_of("robot:\n  port: a\n  home_mm: [1, 2]\n"),
              MatchesRegex(".*c.yaml:3:12: robot.home_mm: expected .x, y, z. .3 numbers.*"));
  EXPECT_THAT(error_of("robot:\n  port: a\n  enabled: maybe\n"),
              MatchesRegex(".*c.yaml:3:12: robot.enabled: expected true or false.*"));
  EXPECT_THAT(error_of("robot:\n  port: a\n  limits: 4\n"),
              MatchesRegex(".*c.yaml:3:11: robot.limits: expected a map with key 'max_mm'.*"));
}

TEST(Config, OutOfRangeAndChoices) {
  EXPECT_THAT(error_of("robot:\n  port: a\n  speed_mm_s: 5000\n"),
              MatchesRegex(".*c.yaml:3:15: robot.speed_mm_s: value 5000 out of range \\[1, "
                           "1000\\] mm/s"));
  EXPECT_THAT(error_of("robot:\n  port: a\n  mode: wobble\n"),
              MatchesRegex(".*c.yaml:3:9: robot.mode: 'wobble' is not one of: clamp, refuse"));
}

// Ranges and values print as they were written (the shortest text that reads back as the
// number), not in six significant digits: 1234567.5, not 1.23457e+06; 0.05, not 0.050000.
TEST(Config, OutOfRangeNumbersPrintAsWritten) {
  const calfree::Schema s = {param::number("ratio", 0.5, "", "ratio", 0.05, 0.99),
                             param::number("far_mm", 1, "mm", "far", 0.5, 1234567.5)};
  const auto file = calfree::test::write_file(test_dir() / "c.yaml",
                                              "robot:\n  ratio: 0.001\n  far_mm: 2345678.25\n");
  calfree::engine::ConfigErrors errors;
  Config::load_file(file).section("robot", s, {}, &errors);
  ASSERT_EQ(errors.size(), 2u);
  try {
    errors.throw_if_any();
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), MatchesRegex(".*c.yaml:2:10: robot.ratio: value 0.001 out of range "
                                       "\\[0.05, 0.99\\]\n"
                                       ".*c.yaml:3:11: robot.far_mm: value 2345678.25 out of range "
                                       "\\[0.5, 1234567.5\\] mm"));
  }
}

TEST(Config, MissingRequiredKeyPointsAtSection) {
  EXPECT_THAT(error_of("robot:\n  count: 1\n"),
              MatchesRegex(".*c.yaml:1:1: robot: missing required key 'port'.*"));
}

TEST(Config, YamlSyntaxErrorHasLocation) {
  EXPECT_THAT(error_of("robot:\n  port: [a, b\n"),
              MatchesRegex(".*c.yaml:[0-9]+:[0-9]+: YAML error.*"));
}

TEST(Config, IncludeAndOverride) {
  calfree::test::write_file(test_dir() / "base.yaml",
                            "robot:\n  plugin: x\n  port: /dev/a\n  count: 2\n  limits:\n    "
                            "max_mm: 10\n");
  const auto file = calfree::test::write_file(test_dir() / "top.yaml",
                                              "include: base.yaml\nrobot:\n  count: 4\n");
  const auto p =
      Config::load_file(file, {"robot.limits.max_mm=20"}).section("robot", schema(), {"plugin"});
  EXPECT_EQ(p.text("port"), "/dev/a");              // from the include
  EXPECT_EQ(p.integer("count"), 4);                 // overridden by the including file
  EXPECT_DOUBLE_EQ(p.number("limits.max_mm"), 20);  // overridden by --set
  EXPECT_EQ(p.where("limits.max_mm"), "--set robot.limits.max_mm");
  EXPECT_THAT(p.where("port"), HasSubstr("base.yaml:3:"));
}

TEST(Config, ChangingThePluginDropsIncludedKeys) {
  calfree::test::write_file(test_dir() / "sim.yaml", "robot:\n  plugin: sim\n  model: pa10\n");
  const auto file = calfree::test::write_file(
      test_dir() / "hw.yaml", "include: sim.yaml\nrobot:\n  plugin: x\n  port: /dev/b\n");
  const auto c = Config::load_file(file);
  EXPECT_EQ(c.find("robot.model"), nullptr);
  EXPECT_EQ(c.section("robot", schema(), {"plugin"}).text("port"), "/dev/b");
  // the same through --set
  const auto c2 = Config::load_file((test_dir() / "sim.yaml").string(), {"robot.plugin=x"});
  EXPECT_EQ(c2.find("robot.model"), nullptr);
}

TEST(Config, BadSetAndIncludeCycle) {
  EXPECT_THAT(error_of("robot:\n  port: a\n", {"nonsense"}), HasSubstr("expected KEY=VALUE"));
  EXPECT_THAT(error_of("robot:\n  port: a\n", {"robot.count=x"}),
              HasSubstr("--set robot.count: robot.count: expected an integer"));
  calfree::test::write_file(test_dir() / "loop_a.yaml", "include: loop_b.yaml\n");
  calfree::test::write_file(test_dir() / "loop_b.yaml", "include: loop_a.yaml\n");
  EXPECT_THROW(
      {
        try {
          Config::load_file((test_dir() / "loop_a.yaml").string());
        } catch (const ConfigError& e) {
          EXPECT_THAT(e.what(), HasSubstr("include cycle"));
          throw;
        }
      },
      ConfigError);
}

// A hang that fuzz/config_fuzzer reports (-timeout): each line an alias of the map before it,
// twice, so 30 short lines name 2^30 keys. Flattening stops at a bound instead.
TEST(Config, AliasesThatMultiplyAMapAreRefused) {
  std::string yaml = "robot:\n  port: a\nl0: &l0 {a: 1, b: 2}\n";
  for (int i = 1; i <= 16; ++i)
    yaml += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " {a: *l" +
            std::to_string(i - 1) + ", b: *l" + std::to_string(i - 1) + "}\n";
  EXPECT_THAT(error_of(yaml),
              MatchesRegex(".*c.yaml:[0-9]+:[0-9]+: more than 10000 entries in one document .*"));
  // anchors and aliases themselves stay fine
  EXPECT_EQ(error_of("base: &b {port: a}\nrobot: *b\n"), "");
}

// found by fuzz/config_fuzzer (fuzz/regressions/config_fuzzer/): an alias inside its own anchor
// is a map nested without end; flattening it overflowed the stack
TEST(Config, AnAliasInsideItsOwnAnchorIsRefused) {
  EXPECT_THAT(error_of("robot: {plugin: mock}\nk: &l {a: *l, b: 1}\n"),
              MatchesRegex(".*c.yaml:[0-9]+:[0-9]+: nested deeper than 32 levels .*"));
  EXPECT_THAT(error_of("robot: &r {plugin: mock, x: [*r]}\n"),
              MatchesRegex(".*c.yaml:[0-9]+:[0-9]+: nested deeper than 32 levels .*"));
  EXPECT_THAT(error_of("robot: {plugin: mock}\n", {"robot.x=&a [1, *a]"}),
              MatchesRegex("--set robot.x:1:[0-9]+: nested deeper than 32 levels .*"));
}

TEST(Config, MissingFile) {
  try {
    Config::load_file((test_dir() / "nope.yaml").string());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("nope.yaml: cannot open config"));
  }
}

}  // namespace
