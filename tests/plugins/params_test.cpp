// The SDK's Params and seeds.
#include <calfree/params.hpp>
#include <calfree/types.hpp>

#include <gtest/gtest.h>

#include <limits>
#include <set>
#include <string>
#include <vector>

namespace {

calfree::Params make() {
  calfree::Params p("robot");
  p.set("speed", {2.5, "c.yaml:3:4", "/cfg"});
  p.set("count", {std::int64_t{7}, "default", ""});
  p.set("model", {std::string("models/arm.urdf"), "c.yaml:5:10", "/cfg"});
  p.set("home", {std::vector<double>{1, 2, 3}, "default", ""});
  return p;
}

TEST(Params, TypedGetters) {
  const auto dut = make();
  EXPECT_DOUBLE_EQ(dut.number("speed"), 2.5);
  EXPECT_DOUBLE_EQ(dut.number("count"), 7.0);  // an integer reads as a number
  EXPECT_EQ(dut.integer("count"), 7);
  EXPECT_EQ(dut.vec3("home"), calfree::Vec3(1, 2, 3));
  EXPECT_EQ(dut.path("model"), "/cfg/models/arm.urdf");  // relative to the config file
}

TEST(Params, ErrorsNameTheKeyAndPlace) {
  const auto dut = make();
  try {
    dut.text("speed");
    FAIL();
  } catch (const calfree::ConfigError& e) {
    EXPECT_STREQ(e.what(), "c.yaml:3:4: robot.speed: not a string");
  }
  try {
    dut.fail("model", "no link named 'tip'");
    FAIL();
  } catch (const calfree::ConfigError& e) {
    EXPECT_STREQ(e.what(), "c.yaml:5:10: robot.model: no link named 'tip'");
  }
  EXPECT_THROW(dut.number("nope"), calfree::ConfigError);
}

TEST(Seeds, EpisodeSeedsAreStableAndDistinct) {
  EXPECT_EQ(calfree::episode_seed(1, 0), calfree::episode_seed(1, 0));
  std::set<std::uint64_t> seen;
  for (std::uint64_t run = 0; run < 10; ++run)
    for (std::uint64_t i = 0; i < 1000; ++i) seen.insert(calfree::episode_seed(run, i));
  EXPECT_EQ(seen.size(), 10000u);
}

// A typed parameter struct: defaults in the members, everything else in one field list.
struct Settle {
  double tip_mm = 0.5;
  int cycles = 3;
  static calfree::Fields<Settle> fields() {
    using namespace calfree::param;
    return {field("tip_mm", &Settle::tip_mm, "mm", "settled within", 0, 10),
            field("cycles", &Settle::cycles, "", "cycles settled", 1, 1e12)};
  }
};
struct Gantry {
  enum class Homing { Switch, Index };
  double speed_mm_s = 200;
  std::string port;
  std::string model = "gantry.urdf";
  Homing homing = Homing::Index;
  std::string mode = "fast";
  bool verbose = false;
  calfree::Vec3 home_mm{0, 0, 300};
  std::vector<double> gains{1, 2};
  std::vector<std::string> axes{"x", "y"};
  Settle settle;
  Settle park{.tip_mm = 2, .cycles = 9};
  static calfree::Fields<Gantry> fields() {
    using P = Gantry;
    using namespace calfree::param;
    return list<P>(
        field("speed_mm_s", &P::speed_mm_s, "mm/s", "top speed", 1, 5000),
        required(field("port", &P::port, "", "serial device")), file("model", &P::model, "model"),
        one_of("homing", &P::homing, {{"switch", Homing::Switch}, {"index", Homing::Index}},
               "how the axes find zero"),
        one_of("mode", &P::mode, {"fast", "safe"}, "motion profile"),
        field("verbose", &P::verbose, "", "log every command"),
        field("home_mm", &P::home_mm, "mm", "home"), field("gains", &P::gains, "", "gains"),
        field("axes", &P::axes, "", "axes"), group("settle.", &P::settle, Settle::fields()),
        group("park.", &P::park, Settle::fields()));
  }
};

TEST(TypedParams, TheSchemaComesFromTheFieldsWithTheMembersDefaults) {
  const calfree::Schema s = calfree::schema_of<Gantry>();
  std::vector<std::string> keys;
  for (const auto& spec : s) keys.push_back(spec.key);
  EXPECT_EQ(keys, (std::vector<std::string>{"speed_mm_s", "port", "model", "homing", "mode",
                                            "verbose", "home_mm", "gains", "axes", "settle.tip_mm",
                                            "settle.cycles", "park.tip_mm", "park.cycles"}));
  auto spec = [&](const std::string& key) {
    for (const auto& x : s)
      if (x.key == key) return x;
    ADD_FAILURE() << key;
    return calfree::ParamSpec{};
  };
  EXPECT_EQ(spec("speed_mm_s").type, calfree::ParamType::Number);
  EXPECT_EQ(calfree::to_yaml(*spec("speed_mm_s").fallback), "200");
  EXPECT_EQ(spec("speed_mm_s").unit, "mm/s");
  EXPECT_EQ(spec("speed_mm_s").max, 5000);
  EXPECT_FALSE(spec("port").fallback);  // required
  EXPECT_EQ(spec("homing").type, calfree::ParamType::String);
  EXPECT_EQ(calfree::to_yaml(*spec("homing").fallback), "index");
  EXPECT_EQ(spec("homing").choices, (std::vector<std::string>{"switch", "index"}));
  EXPECT_EQ(spec("mode").choices, (std::vector<std::string>{"fast", "safe"}));
  EXPECT_EQ(spec("verbose").type, calfree::ParamType::Bool);
  EXPECT_EQ(spec("home_mm").type, calfree::ParamType::Vec3);
  EXPECT_EQ(calfree::to_yaml(*spec("home_mm").fallback), "[0, 0, 300]");
  EXPECT_EQ(spec("gains").type, calfree::ParamType::NumberList);
  EXPECT_EQ(spec("axes").type, calfree::ParamType::StringList);
  // a group's defaults are the outer struct's member: two groups, two sets of defaults
  EXPECT_EQ(calfree::to_yaml(*spec("settle.tip_mm").fallback), "0.5");
  EXPECT_EQ(calfree::to_yaml(*spec("park.tip_mm").fallback), "2");
  EXPECT_EQ(calfree::to_yaml(*spec("park.cycles").fallback), "9");
  EXPECT_EQ(spec("park.cycles").type, calfree::ParamType::Int);
  // an int member's key never holds more than an int: the range is cut to the member's
  EXPECT_EQ(spec("park.cycles").max, static_cast<double>(std::numeric_limits<int>::max()));
  EXPECT_EQ(spec("park.cycles").min, 1);
}

TEST(TypedParams, LoadReadsEveryFieldIntoItsMember) {
  calfree::Params p("robot");
  // what the engine hands a plugin: every key of the schema, defaults filled in
  for (const auto& spec : calfree::schema_of<Gantry>())
    if (spec.fallback) p.set(spec.key, {*spec.fallback, "default", ""});
  p.set("port", {std::string("/dev/ttyUSB0"), "c.yaml:2:9", "/cfg"});
  p.set("model", {std::string("arm/gantry.urdf"), "c.yaml:3:10", "/cfg"});
  p.set("homing", {std::string("switch"), "c.yaml:4:10", "/cfg"});
  p.set("speed_mm_s", {std::int64_t{250}, "c.yaml:5:10", "/cfg"});  // an integer for a number
  p.set("park.cycles", {std::int64_t{4}, "c.yaml:6:10", "/cfg"});
  p.set("home_mm", {std::vector<double>{1, 2, 3}, "c.yaml:7:10", "/cfg"});
  p.set("axes", {std::vector<std::string>{"z"}, "c.yaml:8:10", "/cfg"});
  p.set("verbose", {true, "c.yaml:9:10", "/cfg"});
  const Gantry g = calfree::load<Gantry>(p);
  EXPECT_EQ(g.port, "/dev/ttyUSB0");
  EXPECT_EQ(g.model, "/cfg/arm/gantry.urdf");  // file(): relative to the config file
  EXPECT_EQ(g.homing, Gantry::Homing::Switch);
  EXPECT_EQ(g.speed_mm_s, 250);
  EXPECT_EQ(g.park.cycles, 4);
  EXPECT_EQ(g.park.tip_mm, 2);
  EXPECT_EQ(g.settle.cycles, 3);
  EXPECT_EQ(g.home_mm, calfree::Vec3(1, 2, 3));
  EXPECT_EQ(g.axes, std::vector<std::string>{"z"});
  EXPECT_TRUE(g.verbose);
  EXPECT_EQ(g.mode, "fast");
}

}  // namespace
