// A robot plugin whose manifest is broken in the way BAD_CASE names (set by CMake): the loader
// must refuse it before calling anything in it.
#include <calfree/plugin.hpp>

#include <stdexcept>

namespace {

class ThrowingRobot : public calfree::Robot {
 public:
  static calfree::Schema schema() { return {}; }
  explicit ThrowingRobot(const calfree::Params&) {
    throw std::runtime_error("cannot open the arm: boom");
  }
  calfree::RobotState state() override { return {}; }
  void advance(double) override {}
  calfree::MoveResult home() override { return {}; }
  void stop() override {}

 protected:
  calfree::MoveResult do_move_by(const calfree::Vec3&) override { return {}; }
  void do_set_goal(const calfree::Vec3&) override {}
};

calfree::Robot* make(const calfree::Params& p) { return new ThrowingRobot(p); }

calfree::PluginManifest manifest() {
  calfree::PluginManifest m{calfree::kAbiVersion,
                            calfree::abi_handshake(),
                            calfree::PluginKind::Robot,
                            BAD_NAME,
                            "0.1.0",
                            "broken on purpose for the loader tests",
                            &ThrowingRobot::schema,
                            &make,
                            nullptr,
                            nullptr,
                            nullptr};
#if BAD_CASE == 1
  m.abi_version = 999;
#elif BAD_CASE == 2
  m.handshake.robot_size += 8;
#endif
  return m;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const calfree::PluginManifest*
calfree_plugin_manifest() {
  static const calfree::PluginManifest m = manifest();
  return &m;
}
