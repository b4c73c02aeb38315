// The three vision plugins as the engine loads them: shared libraries opened with dlopen, their
// manifests checked, instances made through the factory. The rendered plugin is also run next to
// libGL loaded into the global namespace (as a GUI toolkit would), and cross-checked against
// projected on the mock robot plugin.
#include <gtest/gtest.h>
#include <calfree/plugin.hpp>
#include <calfree/scene.hpp>

#include <dlfcn.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "support.hpp"

#include <filesystem>
#include <memory>
#include <random>

namespace calfree {
namespace {

const PluginManifest* load(const std::string& name) {
  const std::string path = std::string(CALFREE_TEST_PLUGIN_DIR) + "/calfree-" + name + ".so";
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    ADD_FAILURE() << dlerror();
    return nullptr;
  }
  const auto* abi = static_cast<const PluginAbi*>(dlsym(handle, CALFREE_PLUGIN_ABI_NAME));
  if (!abi) {
    ADD_FAILURE() << path << ": no " << CALFREE_PLUGIN_ABI_NAME;
    return nullptr;
  }
  EXPECT_EQ(abi_mismatch(*abi), "") << path;
  auto entry =
      reinterpret_cast<const PluginManifest* (*)()>(dlsym(handle, CALFREE_PLUGIN_ENTRY_NAME));
  if (!entry) {
    ADD_FAILURE() << path << ": no " << CALFREE_PLUGIN_ENTRY_NAME;
    return nullptr;
  }
  return entry();
}

std::unique_ptr<Vision> make(const PluginManifest& m, const CameraRig& rig, Robot& robot,
                             std::map<std::string, ParamValue> o = {}) {
  return std::unique_ptr<Vision>(
      m.make_vision(test::make_params(m.schema(), "vision", o), VisionContext{rig, robot}));
}

TEST(Plugins, ManifestsAndSchemas) {
  for (const char* name : {"rendered", "projected", "captured"}) {
    const PluginManifest* m = load(name);
    ASSERT_TRUE(m) << name;
    EXPECT_EQ(m->kind, PluginKind::Vision);
    EXPECT_STREQ(m->name, name);
    ASSERT_TRUE(m->make_vision);
    EXPECT_FALSE(m->make_robot || m->make_learner);
    const Schema s = m->schema();
    EXPECT_FALSE(s.empty());
    for (const ParamSpec& p : s) {
      EXPECT_FALSE(p.doc.empty()) << name << "." << p.key;
      EXPECT_TRUE(p.fallback.has_value()) << name << "." << p.key << " has a default";
    }
  }
}

TEST(Plugins, SceneBackendsRefuseARobotWithoutScene) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  for (const char* name : {"rendered", "projected"}) {
    const PluginManifest* m = load(name);
    ASSERT_TRUE(m);
    try {
      make(*m, rig, robot);
      FAIL() << name;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()), std::string("vision '") + name +
                                           "' needs a simulated robot; this robot has no scene");
    }
  }
}

// libGL in the global namespace exports every gl* symbol too; the renderer binds its GL calls to
// OSMesa's own entry points, so it keeps working.
TEST(Plugins, RenderedWorksNextToLibGL) {
  ASSERT_TRUE(dlopen("libGL.so.1", RTLD_NOW | RTLD_GLOBAL)) << dlerror();
  const PluginManifest* m = load("rendered");
  ASSERT_TRUE(m);
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  const CameraRig rig = test::standard_rig();
  auto dut = make(*m, rig, robot);
  EXPECT_TRUE(dut->observe().complete());
}

TEST(Plugins, CapturedReplaysAnImageSequence) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("calfree_plugins_" + std::to_string(getpid()));
  fs::create_directories(dir);
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(38, 30, 30));
  cv::circle(m, {160, 120}, 8, cv::Scalar(250, 250, 250), cv::FILLED);
  cv::circle(m, {230, 80}, 12, cv::Scalar(13, 13, 230), cv::FILLED);
  cv::imwrite((dir / "f_0000.png").string(), m);
  const PluginManifest* man = load("captured");
  ASSERT_TRUE(man);
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const std::string seq = (dir / "f_%04d.png").string();
  auto dut = make(*man, rig, robot, {{"sources", std::vector<std::string>{seq, seq}}});
  const Observation obs = dut->observe();
  ASSERT_TRUE(obs.complete());
  EXPECT_LT((obs.cameras[1].target.px - Vec2(230.5, 80.5)).norm(), 0.3);
  fs::remove_all(dir);
}

// The lead's mock robot plugin, seen through both scene backends.
TEST(Plugins, RenderedAgreesWithProjectedOnTheMockRobot) {
  const PluginManifest* mock = load("mock");
  ASSERT_TRUE(mock);
  ASSERT_EQ(mock->kind, PluginKind::Robot);
  std::unique_ptr<Robot> robot(mock->make_robot(test::make_params(mock->schema(), "robot")));
  SimScene* scene = robot->scene();
  ASSERT_TRUE(scene);
  const CameraRig rig = test::standard_rig();
  auto rendered = make(*load("rendered"), rig, *robot);
  auto projected = make(*load("projected"), rig, *robot);
  Rng rng(episode_seed(7, 3));
  std::uniform_real_distribution<double> u(-1, 1);
  int compared = 0;
  double worst = 0;
  for (int i = 0; i < 80; ++i) {
    robot->home();
    robot->move_by({150 * u(rng), 150 * u(rng), 150 * u(rng)});
    const Vec3 tip = scene->tip_marker();
    scene->set_target(tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
    bool in_view = true;
    for (int c = 0; c < 2; ++c)
      in_view = in_view && test::fully_in_view(*scene, rig.cameras[c], "target") &&
                test::fully_in_view(*scene, rig.cameras[c], "tip_marker", {"tool"});
    if (!in_view) continue;
    const Observation r = rendered->observe(), p = projected->observe();
    ASSERT_TRUE(r.complete() && p.complete()) << i;
    ++compared;
    for (int c = 0; c < 2; ++c) {
      worst = std::max(worst, (r.cameras[c].tip.px - p.cameras[c].tip.px).norm());
      worst = std::max(worst, (r.cameras[c].target.px - p.cameras[c].target.px).norm());
    }
  }
  EXPECT_GE(compared, 30);
  EXPECT_LT(worst, 1.0);
}

}  // namespace
}  // namespace calfree
