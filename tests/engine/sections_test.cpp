// The engine's sections as typed structs (engine/sections.hpp): a key set in a config file or
// with --set arrives in its struct's member through Setup, a key left out holds the member's
// initializer, and the checks across keys still name the key's place in the file.
#include <calfree/engine/sections.hpp>
#include <calfree/engine/setup.hpp>
#include <support/files.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace calfree::engine {
namespace {

using ::testing::HasSubstr;

const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "sections";

std::shared_ptr<const Setup> setup_of(const std::string& yaml,
                                      const std::vector<std::string>& sets = {}) {
  const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  return Setup::load(test::write_file(kDir / name / "c.yaml", yaml), sets);
}

TEST(EngineSections, FileAndSetValuesArriveInTheStructs) {
  const auto setup = setup_of(
      "cameras:\n"
      "  b:\n"
      "    fov_deg: 50\n"
      "track:\n"
      "  recover:\n"
      "    backoff_mm_s: 450\n",
      {"database.answer=mean", "episode.max_moves=42", "track.trajectory=line",
       "pretrain.seed=11"});
  const auto cameras = setup->section<CamerasSection>();
  EXPECT_EQ(cameras.b.fov_deg, 50);
  EXPECT_EQ(cameras.a.fov_deg, 60);
  // the two groups of one struct keep their own defaults
  EXPECT_EQ(cameras.a.position_mm, Vec3(-150, 100, 80));
  EXPECT_EQ(cameras.b.position_mm, Vec3(-150, -100, 80));
  EXPECT_EQ(setup->rig().cameras[1].fov_y_deg, 50);
  EXPECT_EQ(setup->rig().cameras[0].fov_y_deg, 60);
  const auto track = setup->section<TrackSection>();
  EXPECT_EQ(track.recover.backoff_mm_s, 450);
  EXPECT_EQ(track.recover.predict_s, 0);
  EXPECT_EQ(track.path.trajectory, "line");
  EXPECT_EQ(setup->section<DatabaseSection>().answer.mode, AnswerOptions::Mode::Mean);
  EXPECT_EQ(setup->section<EpisodeSection>().limits.max_moves, 42);
  EXPECT_EQ(setup->section<EpisodeSection>().limits.max_observations, 600);
  EXPECT_EQ(setup->section<PretrainSection>().seed, 11u);
}

// Every key of `S` read through the engine from a config without the section equals the
// struct's initializer (schema_of's default), key by key.
template <typename S>
void expect_defaults(const Setup& setup) {
  const Schema defaults = schema_of<S>();
  const Schema loaded = schema_of<S>(S::fields(), setup.section<S>());
  ASSERT_EQ(loaded.size(), defaults.size());
  for (std::size_t i = 0; i < defaults.size(); ++i)
    EXPECT_EQ(loaded[i].fallback, defaults[i].fallback) << S::kSection << "." << defaults[i].key;
  EXPECT_EQ(engine_sections().at(S::kSection).size(), defaults.size());
}

TEST(EngineSections, KeysLeftOutHoldTheInitializers) {
  const auto setup = setup_of("report:\n  dir: out\n");
  expect_defaults<CamerasSection>(*setup);
  expect_defaults<DatabaseSection>(*setup);
  expect_defaults<TargetsSection>(*setup);
  expect_defaults<PretrainSection>(*setup);
  expect_defaults<EvalSection>(*setup);
  expect_defaults<TrackSection>(*setup);
  expect_defaults<ReportSection>(*setup);
  expect_defaults<TruthSection>(*setup);
  expect_defaults<EpisodeSection>(*setup);
  EXPECT_EQ(engine_sections().size(), 9u);  // a section added here is added above
}

TEST(EngineSections, WaypointsNotInThreesAreRefusedAtTheirKey) {
  try {
    setup_of("track:\n  trajectory: waypoints\n  waypoints_mm: [700, -100, 550, 800]\n");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("c.yaml:3:"));
    EXPECT_THAT(e.what(), HasSubstr("track.waypoints_mm: needs at least two points, three "
                                    "numbers (x, y, z) each"));
  }
  // the same list is fine for a path that does not use it
  EXPECT_NO_THROW(
      setup_of("track:\n  trajectory: circle\n  waypoints_mm: [700, -100, 550, 800]\n"));
}

}  // namespace
}  // namespace calfree::engine
