#include "support.hpp"

#include <dlfcn.h>

#include <mutex>
#include <stdexcept>

#ifndef CALFREE_TEST_PLUGIN_DIR
#error "CALFREE_TEST_PLUGIN_DIR must name the build's plugin folder"
#endif

namespace calfree::test {

Params params_from(const Schema& schema, const std::string& section,
                   const std::map<std::string, ParamValue>& overrides) {
  Params p(section);
  for (const ParamSpec& spec : schema) {
    auto it = overrides.find(spec.key);
    if (it != overrides.end()) {
      p.set(spec.key, {it->second, "test", ""});
    } else if (spec.fallback) {
      p.set(spec.key, {*spec.fallback, "default", ""});
    }
  }
  for (const auto& [k, v] : overrides)
    if (!p.has(k)) throw std::invalid_argument("override of unknown key " + section + "." + k);
  return p;
}

const PluginManifest& load_plugin(const std::string& name) {
  static std::mutex m;
  static std::map<std::string, const PluginManifest*> loaded;
  std::lock_guard<std::mutex> lock(m);
  if (auto it = loaded.find(name); it != loaded.end()) return *it->second;
  const std::string path = std::string(CALFREE_TEST_PLUGIN_DIR) + "/calfree-" + name + ".so";
  void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) throw std::runtime_error("dlopen " + path + ": " + ::dlerror());
  const auto* abi = static_cast<const PluginAbi*>(::dlsym(h, CALFREE_PLUGIN_ABI_NAME));
  if (!abi) throw std::runtime_error(path + ": no " CALFREE_PLUGIN_ABI_NAME);
  if (const std::string why = abi_mismatch(*abi); !why.empty())
    throw std::runtime_error(path + ": " + why);
  using Entry = const PluginManifest* (*)();
  auto entry = reinterpret_cast<Entry>(::dlsym(h, CALFREE_PLUGIN_ENTRY_NAME));
  if (!entry) throw std::runtime_error(path + ": no " CALFREE_PLUGIN_ENTRY_NAME);
  const PluginManifest* mf = entry();
  if (name != mf->name) throw std::runtime_error(path + ": names itself " + mf->name);
  loaded[name] = mf;
  return *mf;
}

std::unique_ptr<Robot> make_robot(const std::string& plugin,
                                  const std::map<std::string, ParamValue>& overrides) {
  const PluginManifest& mf = load_plugin(plugin);
  if (mf.kind != PluginKind::Robot) throw std::runtime_error(plugin + " is not a robot");
  return std::unique_ptr<Robot>(mf.make_robot(params_from(mf.schema(), "robot", overrides)));
}

std::unique_ptr<Vision> make_vision(const std::string& plugin, const VisionContext& context,
                                    const std::map<std::string, ParamValue>& overrides) {
  const PluginManifest& mf = load_plugin(plugin);
  if (mf.kind != PluginKind::Vision) throw std::runtime_error(plugin + " is not a vision");
  return std::unique_ptr<Vision>(
      mf.make_vision(params_from(mf.schema(), "vision", overrides), context));
}

std::unique_ptr<Learner> make_learner(const std::string& plugin,
                                      const std::map<std::string, ParamValue>& overrides) {
  const PluginManifest& mf = load_plugin(plugin);
  if (mf.kind != PluginKind::Learner) throw std::runtime_error(plugin + " is not a learner");
  return std::unique_ptr<Learner>(mf.make_learner(params_from(mf.schema(), "learner", overrides)));
}

RobotState PointRobot::do_state() {
  RobotState s;
  s.tip_mm = tip_;
  return s;
}

MoveResult PointRobot::do_move_by(const Vec3& d) {
  commands.push_back(d);
  tip_ += d;
  MoveResult r;
  r.tip_mm = r.commanded_mm = tip_;
  return r;
}

CameraRig AnalyticVision::analytic_rig() {
  CameraRig rig;
  for (CameraModel& cam : rig.cameras) cam.width = cam.height = 1000000;
  return rig;
}

Observation AnalyticVision::do_observe() {
  const Vec3 tip = robot_.state().tip_mm;
  const Vec2 centre(500000, 500000);
  Observation o;
  for (int i = 0; i < 2; ++i) {
    o.cameras[i].tip = {true, centre, 0};
    o.cameras[i].target = {true, centre + (i == 0 ? fa_(tip) : fb_(tip)), 0};
  }
  if (visible_ && !visible_(tip)) o.cameras[0].target.visible = false;
  return o;
}

Pose look_at(const Vec3& eye, const Vec3& at) {
  const Vec3 z = (at - eye).normalized();
  const Vec3 x = z.cross(Vec3::UnitZ()).normalized();  // image right
  const Vec3 y = z.cross(x);                           // image down
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  Pose p = Pose::Identity();
  p.linear() = r;
  p.translation() = eye;
  return p;
}

CameraRig test_rig() {
  CameraRig rig;
  const Vec3 at(300, 0, 0);
  const Vec3 eyes[2] = {Vec3(-150, 100, 80), Vec3(-150, -100, 80)};
  for (int i = 0; i < 2; ++i) {
    rig.cameras[i].width = 320;
    rig.cameras[i].height = 240;
    rig.cameras[i].fov_y_deg = 60;
    rig.cameras[i].mount = look_at(eyes[i], at);
  }
  rig.grid = GridSize{13, 20};
  return rig;
}

}  // namespace calfree::test
