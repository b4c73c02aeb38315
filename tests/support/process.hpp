// Test support: run a command through the shell and collect its exit status and output.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace calfree::test {

struct Run {
  int status = -1;     // exit status, or -1 if it did not exit normally
  std::string out;     // stdout
  std::string err;     // stderr
};

// Runs `command` with /bin/sh; stdout and stderr are captured separately.
inline Run run(const std::string& command) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string err_file = (dir / ("calfree_test_err_" + std::to_string(::getpid()))).string();
  Run r;
  FILE* p = ::popen((command + " 2>" + err_file).c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  for (std::size_t n; (n = std::fread(buf.data(), 1, buf.size(), p)) > 0;) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  std::filesystem::remove(err_file);
  return r;
}

// Writes `text` to `path` (creating folders) and returns the path.
inline std::string write_file(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace calfree::test
