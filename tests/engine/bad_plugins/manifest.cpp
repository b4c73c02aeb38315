// A robot plugin whose handshake or manifest is broken in the way BAD_CASE names (set by CMake):
// the loader must refuse it before calling anything in it. 0: nothing broken (the factory
// throws), 1: another ABI version, 2: another sizeof(Robot), 3: another SDK version, 4: no
// handshake (a plugin of ABI 6 or before), 5: a symbol that nothing defines.
#include <calfree/plugin.hpp>

#include <stdexcept>

namespace calfree::test {
void defined_nowhere(int);
}

namespace {

using calfree::test::defined_nowhere;

class ThrowingRobot : public calfree::Robot {
 public:
  static calfree::Schema schema() { return {}; }
  explicit ThrowingRobot(const calfree::Params& p) {
    // a function of the SDK that takes a std::string: built with another standard library ABI,
    // the plugin needs a symbol the SDK does not have
    if (p.section().empty()) p.fail("plugin", "no section");
#if BAD_CASE == 5
    defined_nowhere(1);
#endif
    throw std::runtime_error("cannot open the arm: boom");
  }
  calfree::RobotState do_state() override { return {}; }
  void do_advance(double) override {}
  calfree::MoveResult do_home() override { return {}; }
  void do_stop() override {}

 protected:
  calfree::MoveResult do_move_by(const calfree::Vec3&) override { return {}; }
  void do_set_goal(const calfree::Vec3&) override {}
};

calfree::Robot* make(const calfree::Params& p) { return new ThrowingRobot(p); }

// constexpr, as the registration macro's: the handshake is read from the file when dlopen fails
constexpr calfree::PluginAbi abi() {
  calfree::PluginAbi a = calfree::plugin_abi();
#if BAD_CASE == 1
  a.abi_version = 999;
#elif BAD_CASE == 2
  a.robot_size += 8;
#elif BAD_CASE == 3
  a.sdk_version[0] = '9';  // "0.1.0" -> "9.1.0"
#endif
  return a;
}

}  // namespace

#if BAD_CASE != 4
extern "C"
    __attribute__((visibility("default"))) constinit const calfree::PluginAbi calfree_plugin_abi =
        abi();
#endif

extern "C" __attribute__((visibility("default"))) const calfree::PluginManifest*
calfree_plugin_manifest() {
  static const calfree::PluginManifest m{calfree::PluginKind::Robot,
                                         BAD_NAME,
                                         "0.1.0",
                                         "broken on purpose for the loader tests",
                                         &ThrowingRobot::schema,
                                         &make,
                                         nullptr,
                                         nullptr,
                                         nullptr};
  return &m;
}
