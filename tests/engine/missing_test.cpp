// Messages that name what is missing (issue 15): when a marker is not seen, the vision backends
// say which marker, in which camera and why (MarkerSighting::why), and reach / eval / pretrain
// episodes and `calfree track` pass it on; `calfree check --session` explains where the rig's
// cameras look. Real plugins: the simulated PA-10 in Bullet, projected and rendered cameras.
#include <calfree/database.hpp>
#include <calfree/engine/episode.hpp>
#include <calfree/engine/setup.hpp>
#include <calfree/scene.hpp>
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace calfree {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

const std::string kBin = CALFREE_BIN;
const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "missing";

// The embedded default with `vision` as the cameras, at home.
struct Rig {
  std::shared_ptr<const engine::Setup> setup;
  engine::Session session;
  SimScene* scene = nullptr;

  explicit Rig(const std::string& vision, std::vector<std::string> sets = {}) {
    sets.push_back("vision.plugin=" + vision);
    setup = engine::Setup::load("", sets);
    session = setup->make_session();
    session.robot->home();
    scene = session.robot->scene();
  }
  Vec3 eye(int camera) const {
    return (scene->mount_pose() * setup->rig().cameras[camera].mount).translation();
  }
  // A point `beyond_mm` farther than `p` on camera A's line of sight through it.
  Vec3 behind(const Vec3& p, double beyond_mm) const {
    return p + (p - eye(0)).normalized() * beyond_mm;
  }
  const MarkerSighting& target_in_a(const Vec3& target) {
    scene->set_target(target);
    last = session.vision->observe();
    return last.cameras[0].target;
  }
  // The message of one episode of the config's learner with the ball at `target`.
  std::string episode(const Vec3& target) {
    Database db(setup->rig().grid);
    Rng rng(1);
    return engine::run_episode(*setup, session, db, rng, engine::fixed_target(target))
        .result.message;
  }
  Observation last;
};

// The centre of the shape of role `role` nearest to `near`.
Vec3 role_centre(const SimScene& scene, const std::string& role, const Vec3& near) {
  Vec3 best = Vec3::Constant(1e9);
  for (const auto& s : scene.shapes())
    if (s.role == role && (s.pose.translation() - near).norm() < (best - near).norm())
      best = s.pose.translation();
  EXPECT_LT(best.x(), 1e9) << "no shape of role " << role;
  return best;
}

class MissingMarkers : public ::testing::TestWithParam<std::string> {};

TEST_P(MissingMarkers, TargetBehindTheTipMarkerIsHiddenBehindTheTipMarker) {
  Rig rig(GetParam());
  const Vec3 target = rig.behind(rig.scene->tip_marker(), 350);
  EXPECT_THAT(rig.target_in_a(target).why, StartsWith("hidden behind the tip marker ("));
  EXPECT_FALSE(rig.last.cameras[0].target.visible);
  EXPECT_THAT(rig.episode(target),
              HasSubstr("not seen at the start: target in camera A hidden behind the tip marker"));
}

TEST_P(MissingMarkers, TargetBehindTheToolIsHiddenBehindTheTool) {
  Rig rig(GetParam());
  // the tool rod (12 mm thick) just behind the tip marker; the ball far enough behind it to be
  // narrower in the image than the rod
  const Vec3 tip = rig.scene->tip_marker();
  const Vec3 rod = tip + (role_centre(*rig.scene, "tool", tip) - tip).normalized() * 30;
  const Vec3 target = rig.behind(rod, 500);
  EXPECT_THAT(rig.target_in_a(target).why, StartsWith("hidden behind the tool ("));
  EXPECT_THAT(rig.episode(target),
              HasSubstr("not seen at the start: target in camera A hidden behind the tool"));
}

TEST_P(MissingMarkers, TargetInsideTheTableIsHiddenBehindTheTable) {
  // a table raised into the cameras' view, its top at z = 450, the ball sunk into it
  Rig rig(GetParam(), {"robot.table.max_mm=[1150, 600, 450]"});
  const Vec3 target(900, 0, 400);
  EXPECT_THAT(rig.target_in_a(target).why, StartsWith("hidden behind the table (0 % of it"));
  EXPECT_THAT(rig.last.cameras[1].target.why, StartsWith("hidden behind the table"));
}

TEST_P(MissingMarkers, TargetOutOfTheImageNamesTheEdgeAndThePixel) {
  Rig rig(GetParam());
  // far to the arm's left (+y): past the left edge of both images (image right is world -y)
  const Vec3 target = rig.scene->tip_marker() + Vec3(200, 600, 0);
  const std::string why = rig.target_in_a(target).why;
  EXPECT_THAT(why, StartsWith("out of the image, past the left edge (at (-"));
  EXPECT_THAT(why, HasSubstr(" px)"));
  EXPECT_THAT(rig.last.cameras[1].target.why, StartsWith("out of the image, past the left edge"));
  // both cameras, camera A first, with the details
  EXPECT_THAT(rig.episode(target),
              HasSubstr("not seen at the start: target in camera A out of the image, past the "
                        "left edge (at (-"));
  EXPECT_THAT(rig.episode(target), HasSubstr("; target in camera B out of the image"));
}

TEST_P(MissingMarkers, TargetBehindTheCameraSaysSo) {
  Rig rig(GetParam());
  const Vec3 target = rig.scene->tip_marker() - Vec3(600, 0, 0);  // the cameras look along +x
  EXPECT_EQ(rig.target_in_a(target).why, "behind the camera");
  EXPECT_EQ(rig.last.cameras[1].target.why, "behind the camera");
  EXPECT_THAT(rig.episode(target),
              HasSubstr("not seen at the start: target in camera A behind the camera; target in "
                        "camera B behind the camera"));
}

TEST_P(MissingMarkers, VisibleMarkersHaveNoWhy) {
  Rig rig(GetParam());
  rig.target_in_a(Vec3(750, 0, 600));
  ASSERT_TRUE(rig.last.complete());
  for (const auto& c : rig.last.cameras) {
    EXPECT_EQ(c.tip.why, "");
    EXPECT_EQ(c.target.why, "");
  }
  EXPECT_TRUE(unseen_markers(rig.last).empty());
}

INSTANTIATE_TEST_SUITE_P(Backends, MissingMarkers, ::testing::Values("projected", "rendered"),
                         [](const auto& info) { return info.param; });

// The detector's own reasons, where the geometry sees nothing wrong (what captured cameras,
// which have no scene, can say)
TEST(MissingMarkersRendered, BlobBelowMinAreaIsTooSmall) {
  Rig rig("rendered", {"vision.detector.min_area_px=5000"});
  const MarkerSighting& t = rig.target_in_a(Vec3(750, 0, 600));
  EXPECT_THAT(t.why, StartsWith("too small (a blob of "));
  EXPECT_THAT(t.why, HasSubstr(" px, min_area_px 5000)"));
  EXPECT_THAT(rig.episode(Vec3(750, 0, 600)),
              HasSubstr("not seen at the start: tip marker in camera A too small (a blob of "));
}

TEST(MissingMarkersRendered, ColourNotInTheImageIsNotDetected) {
  Rig rig("rendered", {"vision.detector.target.hue_deg=120"});  // looks for a green ball
  EXPECT_EQ(rig.target_in_a(Vec3(750, 0, 600)).why,
            "not detected (no blob of its colour in the image)");
  EXPECT_THAT(rig.episode(Vec3(750, 0, 600)),
              HasSubstr("not seen at the start: target in camera A not detected (no blob of its "
                        "colour in the image); target in camera B not detected"));
}

// Through the program: `reach` prints the episode's message; `track` counts why it lost the
// ball, by marker, camera and kind of reason (no pixels in the keys)
TEST(MissingMarkersCli, ReachNamesTheMarkerTheCameraAndTheReason) {
  std::filesystem::create_directories(kDir);
  const auto db = (kDir / "reach.db").string();
  std::filesystem::remove(db);
  const auto r = test::run(kBin + " reach --set vision.plugin=projected --target -200,0,600 --db " +
                           db + " --json");
  EXPECT_THAT(r.out + r.err, HasSubstr("not seen at the start: target in camera A behind the "
                                       "camera; target in camera B behind the camera"));
}

TEST(MissingMarkersCli, TrackCountsWhyTheBallWasLost) {
  std::filesystem::create_directories(kDir);
  const auto db = (kDir / "track_empty.db").string();
  std::filesystem::remove(db);
  // an empty database: the tip stays home while the ball runs off to the arm's left
  const auto r = test::run(kBin + " track -d 2 --no-report --json --db " + db +
                           " --set vision.plugin=projected --set track.warmup_s=0"
                           " --set track.trajectory=line --set 'track.from_mm=[750,0,600]'"
                           " --set 'track.to_mm=[750,1500,600]' --set track.speed_mm_s=600");
  ASSERT_EQ(r.status, 0) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("lost_why")) << r.out;
  const auto& why = j["lost_why"];
  ASSERT_TRUE(why.contains("target in camera A out of the image, past the left edge")) << why;
  EXPECT_GT(why["target in camera A out of the image, past the left edge"].get<int>(), 50) << why;
  for (const auto& [key, n] : why.items()) EXPECT_THAT(key, Not(HasSubstr("px"))) << key;
  EXPECT_GT(j["lost_fraction"].get<double>(), 0.3);

  // the text summary has the same counts, the commonest first
  const auto t = test::run(kBin + " track -d 2 --no-report --db " + db +
                           " --set vision.plugin=projected --set track.warmup_s=0"
                           " --set track.trajectory=line --set 'track.from_mm=[750,0,600]'"
                           " --set 'track.to_mm=[750,1500,600]' --set track.speed_mm_s=600");
  ASSERT_EQ(t.status, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("track: lost: "));
  EXPECT_THAT(t.out, HasSubstr(" cycles target in camera A out of the image, past the left edge"));
}

// `calfree check --session` explains the rig at home
TEST(CheckRig, DefaultRigPrintsCornersAndShares) {
  auto r = test::run(kBin + " check --session");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("# rig at home: tip marker at ("));
  EXPECT_THAT(r.out, HasSubstr("both cameras see it (hand-eye condition holds)"));
  EXPECT_THAT(r.out, HasSubstr("#   targets corner (600, -200, 450) mm: camera A ("));
  EXPECT_THAT(r.out, HasSubstr("#   targets corner (900, 200, 750) mm: camera A ("));
  // the near bottom corners are just below camera A's or B's image (v 242 of 240), the rest of
  // the box in view
  EXPECT_THAT(r.out, HasSubstr("#   targets corner (600, -200, 450) mm: camera A (280.8, 207.7) "
                               "px, camera B outside, past the bottom edge (270.3, 242.2) px\n"));
  EXPECT_THAT(r.out, HasSubstr("#   targets box in view of both cameras: 98 % (of 7 x 7 x 7 "
                               "points; camera A 99 %, camera B 99 %)"));
  EXPECT_THAT(r.out, HasSubstr("within one move of home (robot.max_move_mm "));

  r = test::run(kBin + " check --session --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rig = nlohmann::json::parse(r.out)["rig"];
  EXPECT_TRUE(rig["hand_eye"].get<bool>());
  ASSERT_EQ(rig["corners"].size(), 8u);
  int inside = 0;
  for (const auto& c : rig["corners"]) {
    inside += (c["a"]["where"] == "in the image") + (c["b"]["where"] == "in the image");
    EXPECT_EQ(c["a"]["px"].size(), 2u);
  }
  EXPECT_EQ(inside, 14);  // 8 corners x 2 cameras, less the two near bottom corners
  EXPECT_EQ(rig["corners"][0]["mm"], nlohmann::json({600, -200, 450}));
  EXPECT_EQ(rig["corners"][0]["b"]["where"], "outside, past the bottom edge");
  EXPECT_NEAR(rig["view_share"].get<double>(), 0.98, 0.005);
  EXPECT_EQ(rig["grid"], 7);
  EXPECT_GT(rig["reach_share"].get<double>(), 0.0);
  EXPECT_LE(rig["usable_share"].get<double>(), rig["view_share"].get<double>());
  // without --session nothing is built: no rig
  r = test::run(kBin + " check --json");
  EXPECT_TRUE(nlohmann::json::parse(r.out)["rig"].is_null()) << r.out;
}

TEST(CheckRig, TargetsBoxOutOfViewIsRefused) {
  // the box behind the cameras
  auto r = test::run(kBin +
                     " check --session --set 'targets.min_mm=[-900,-200,450]'"
                     " --set 'targets.max_mm=[-600,200,750]'");
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("no part of the targets box is in view of both cameras from home "
                               "(camera A sees 0 % of it, camera B 0 %)"));
  EXPECT_THAT(r.out, HasSubstr("targets corner (-900, -200, 450) mm: camera A behind the camera, "
                               "camera B behind the camera"));
  // far to the side: outside the images
  r = test::run(kBin +
                " check --session --set 'targets.min_mm=[700,1500,450]'"
                " --set 'targets.max_mm=[900,1700,750]'");
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("no part of the targets box is in view of both cameras"));
  EXPECT_THAT(r.out, HasSubstr("targets corner (700, 1500, 450) mm: camera A outside, past the "
                               "left and bottom edges (-2260.2, 472.6) px, camera B outside, past "
                               "the left edge (-240.2, 147.3) px"));
}

// the hand-eye condition: a camera that does not see the tip at home is refused before anything
// else is said about the rig
TEST(CheckRig, TipOutsideAnImageIsRefused) {
  auto r = test::run(kBin + " check --session --set 'cameras.a.look_at_mm=[300,300,0]'");
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("cameras.a.look_at_mm: camera A cannot see the tip: it would be at "
                               "(453, 242), outside the 320 x 240 image (hand-eye condition)"));
  EXPECT_THAT(r.out, Not(HasSubstr("# rig at home")));
  r = test::run(kBin +
                " check --session --set 'cameras.b.position_mm=[400,-100,80]'"
                " --set 'cameras.b.look_at_mm=[800,0,0]'");
  EXPECT_EQ(r.status, 2) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("camera B cannot see the tip: the tip is behind the camera "
                               "(hand-eye condition)"));
}

}  // namespace
}  // namespace calfree
