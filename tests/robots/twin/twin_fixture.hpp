// Test helpers: the mock robot (robots/mock/mock_robot.cpp compiled into the test) served by a
// SerialDevice on a real pseudo-terminal.
#pragma once

#include <calfree/plugin.hpp>
#include <calfree/twin/pty.hpp>
#include <calfree/twin/serial_device.hpp>

#include <map>
#include <memory>
#include <string>

extern "C" const calfree::PluginManifest* calfree_plugin_manifest();

namespace calfree::test {

// The mock robot with its defaults (home [450, 0, 600], workspace [0,-600,100]..[1100,600,1200])
// and `overrides` on top.
inline std::unique_ptr<Robot> make_mock(const std::map<std::string, ParamValue>& overrides = {}) {
  const PluginManifest* m = calfree_plugin_manifest();
  Params p("robot");
  for (const ParamSpec& s : m->schema())
    if (s.fallback) p.set(s.key, {*s.fallback, "default", ""});
  for (const auto& [k, v] : overrides) p.set(k, {v, "--set", ""});
  return std::unique_ptr<Robot>(m->make_robot(p));
}

inline const Vec3 kHome{450, 0, 600};

// A mock robot behind a SerialDevice on a pty; the driver opens link.path().
struct Twin {
  explicit Twin(twin::DeviceFaults faults = {}, std::string link_path = {})
      : Twin(options(faults), std::move(link_path), 0) {}
  explicit Twin(twin::DeviceOptions opt) : Twin(std::move(opt), {}, 0) {}
  Twin(twin::DeviceOptions opt, std::string link_path, int)
      : robot(make_mock()),
        link(std::move(link_path)),
        device(*robot, link.release_master(), std::move(opt)) {
    device.start();
  }
  static twin::DeviceOptions options(twin::DeviceFaults faults) {
    twin::DeviceOptions o;
    o.faults = faults;
    return o;
  }
  // the robot's tip, read under the device's lock
  Vec3 tip() {
    std::lock_guard lock(device.robot_mutex());
    return robot->state().tip_mm;
  }
  std::unique_ptr<Robot> robot;
  twin::PtyLink link;
  twin::SerialDevice device;
};

}  // namespace calfree::test
