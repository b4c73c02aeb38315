// The SDK's Params and seeds.
#include <calfree/params.hpp>
#include <calfree/types.hpp>

#include <gtest/gtest.h>

#include <set>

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

}  // namespace
