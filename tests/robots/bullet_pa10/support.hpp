// Helpers shared by the bullet_pa10 tests: Params built from the backend's schema (defaults
// filled in, as the engine does) with overrides placed in a pretend config file.
#pragma once

#include "bullet_pa10.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

namespace calfree::bullet_pa10::test {

// Folder of this test's data (test_arm.urdf); the pretend config file lives here.
inline std::string data_dir() { return CALFREE_TEST_DATA_DIR; }

inline Params make_params(const std::map<std::string, ParamValue>& overrides = {}) {
  Params p("robot");
  for (const auto& s : calfree::schema_of<BulletPa10::Parameters>())
    p.set(s.key, {*s.fallback, "default", ""});
  int line = 1;
  for (const auto& [k, v] : overrides)
    p.set(k, {v, "test.yaml:" + std::to_string(++line) + ":3", data_dir()});
  return p;
}

// Parameters of the 4-joint test arm (position-only IK: it cannot hold an orientation).
inline std::map<std::string, ParamValue> test_arm(std::map<std::string, ParamValue> more = {}) {
  more.emplace("model", std::string("test_arm.urdf"));
  more.emplace("mount_link", std::string("tip"));
  more.emplace("home_deg", std::vector<double>{0, 30, 60, 0});
  more.emplace("ik.hold_orientation", false);
  return more;
}

// A fresh temporary folder for files a test writes.
inline std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("calfree_bullet_pa10_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace calfree::bullet_pa10::test
