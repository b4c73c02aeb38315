// Progress of long work on stderr: a bar redrawn in place on a terminal, plain lines (every
// 10 % or 10 s) when stderr is not a terminal, nothing when quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace calfree::engine {

class Progress {
 public:
  Progress(std::string label, std::int64_t total, bool quiet = false);
  // `done` of `total` finished; `detail` is appended (e.g. "cells 812, hit 61%").
  void update(std::int64_t done, const std::string& detail = "");
  // Ends the bar (newline on a terminal) with a last update.
  void finish(const std::string& detail = "");
  double elapsed_s() const;

 private:
  std::string label_;
  std::int64_t total_;
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point start_, last_line_;
  int last_decile_ = -1;
  std::int64_t done_ = 0;
};

}  // namespace calfree::engine
