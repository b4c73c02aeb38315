// Any serial arm (issue 15): a UR5-like arm that ends in a bare tool flange (ur_arm.urdf; the
// rig tests/rigs/ur_arm.yaml), loaded as the engine loads it, with the real plugins. The backend
// adds the white marker at tip_link + tip_offset_mm, both vision backends see it from home, and
// the learner reaches targets on it; a tip link with a visual of its own keeps it as the marker.
#include <calfree/engine/setup.hpp>
#include <calfree/scene.hpp>
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>

namespace calfree {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

const std::string kRig = std::string(CALFREE_TESTS) + "/rigs/ur_arm.yaml";
const std::string kBin = CALFREE_BIN;
const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "any_arm";

std::vector<VisualShape> with_role(const SimScene& scene, const std::string& role) {
  std::vector<VisualShape> out;
  for (const auto& s : scene.shapes())
    if (s.role == role) out.push_back(s);
  return out;
}

std::string fresh_db(const std::string& name) {
  std::filesystem::create_directories(kDir);
  const auto p = (kDir / name).string();
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p + ext);
  return p;
}

TEST(AnyArm, BareFlangeGetsAWhiteMarkerAtTheOffsetTip) {
  const auto setup = engine::Setup::load(kRig);
  auto robot = setup->make_robot();
  SimScene& scene = *robot->scene();
  // home: tip 100 mm along the flange axis (tool0's z, +x at home) from the flange
  EXPECT_LT((robot->state().tip_mm - Vec3(400, 0, 450)).norm(), 0.01);
  EXPECT_TRUE(scene.tip_marker().isApprox(robot->state().tip_mm));
  // (home_deg to 4 decimals: the tool is along +x within 1e-4 rad)
  EXPECT_LT((scene.tip_marker() - scene.mount_pose() * Vec3(100, 0, 0)).norm(), 0.05);
  // a move turns nothing (the tool is held), the marker follows the tip
  ASSERT_TRUE(robot->move_by(Vec3(150, 80, -60)).ok());
  const Pose mount = scene.mount_pose();
  EXPECT_LT((scene.tip_marker() - mount * Vec3(100, 0, 0)).norm(), 0.05);
  EXPECT_LT((scene.tip_marker() - Vec3(550, 80, 390)).norm(), 1.0);
  const auto markers = with_role(scene, "tip_marker");
  ASSERT_EQ(markers.size(), 1u);
  EXPECT_EQ(markers[0].kind, VisualShape::Kind::Sphere);
  EXPECT_NEAR(markers[0].size.x(), 12, 1e-9);
  EXPECT_EQ(markers[0].rgb, Eigen::Vector3f(1, 1, 1));
  EXPECT_TRUE(markers[0].pose.translation().isApprox(scene.tip_marker(), 1e-9));
  // the UR arm's own shapes: base and six links, nothing white
  for (const auto& s : with_role(scene, "link")) EXPECT_LT(s.rgb.minCoeff(), 0.9f);
  EXPECT_EQ(with_role(scene, "link").size(), 8u);  // the forearm has two

  auto small = engine::Setup::load(kRig, {"robot.marker.radius_mm=8"})->make_robot();
  const auto m8 = with_role(*small->scene(), "tip_marker");
  ASSERT_EQ(m8.size(), 1u);
  EXPECT_NEAR(m8[0].size.x(), 8, 1e-9);
}

TEST(AnyArm, TipLinkWithItsOwnVisualGetsNoExtraMarker) {
  // pa10_7c (the embedded default): link `tip` is its own white sphere
  const auto plain = engine::Setup::load("")->make_robot();
  const auto own = with_role(*plain->scene(), "tip_marker");
  ASSERT_EQ(own.size(), 1u);
  EXPECT_TRUE(own[0].pose.translation().isApprox(plain->scene()->tip_marker(), 1e-9));

  const auto moved =
      engine::Setup::load("", {"robot.tip_offset_mm=[0, 0, 30]", "robot.marker.radius_mm=5"})
          ->make_robot();
  const auto still = with_role(*moved->scene(), "tip_marker");
  ASSERT_EQ(still.size(), 1u);
  EXPECT_NEAR(still[0].size.x(), 12, 1e-9);  // the URDF's sphere, not the backend's
  EXPECT_TRUE(still[0].pose.translation().isApprox(own[0].pose.translation(), 1e-9));
  // the tip moves with the offset (the same home angles): 30 mm further along the tool
  EXPECT_LT((moved->scene()->tip_marker() - Vec3(480, 0, 600)).norm(), 0.1);
  EXPECT_TRUE(moved->scene()->tip_marker().isApprox(moved->state().tip_mm));
}

class AnyArmVision : public ::testing::TestWithParam<std::string> {};

TEST_P(AnyArmVision, SeesTheAddedMarkerAndTheTargetInBothCamerasAtHome) {
  const auto setup = engine::Setup::load(kRig, {"vision.plugin=" + GetParam()});
  engine::Session s = setup->make_session();
  const SimScene& scene = *s.robot->scene();
  const Observation obs = s.vision->observe();
  for (int c = 0; c < 2; ++c) {
    const auto& cam = obs.cameras[c];
    ASSERT_TRUE(cam.tip.visible) << "camera " << c;
    ASSERT_TRUE(cam.target.visible) << "camera " << c;
    const auto px = setup->rig().cameras[c].project(scene.mount_pose(), scene.tip_marker());
    ASSERT_TRUE(px);
    EXPECT_LT((cam.tip.px - *px).norm(), 1.5) << "camera " << c;
    EXPECT_GT(cam.tip.radius_px, 3) << "camera " << c;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, AnyArmVision, ::testing::Values("projected", "rendered"));

// The failure before the marker: every episode on this arm ended "target not seen by camera A
// and camera B at the start". Now one reach on the rendered cameras succeeds, and a short
// pretraining (projected) sees its every target from home.
TEST(AnyArm, ReachAndPretrainOnTheBareFlangeArm) {
  auto r =
      test::run(kBin + " reach -c " + kRig + " --target 650,100,500 --db " + fresh_db("reach.db"));
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("reached"));
  EXPECT_THAT(r.out + r.err, Not(HasSubstr("at the start")));

  r = test::run(kBin + " pretrain -c " + kRig + " -n 100 --no-report --json --db " +
                fresh_db("pretrain.db"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("at the start")));
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["episodes"], 100);
  EXPECT_EQ(j["failed"], 0) << r.out;
  EXPECT_GE(j["converged"].get<int>(), 90) << r.out;
}

}  // namespace
}  // namespace calfree
