#include <calfree/engine/progress.hpp>

#include <unistd.h>

#include <cstdio>

namespace calfree::engine {

Progress::Progress(std::string label, std::int64_t total, bool quiet)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      quiet_(quiet),
      tty_(::isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_line_(start_) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(std::int64_t done, const std::string& detail) {
  done_ = done;
  if (quiet_) return;
  const double t = elapsed_s();
  const double rate = t > 0 ? done / t : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0;
  const double frac = static_cast<double>(done) / total_;
  if (tty_) {
    constexpr int kWidth = 28;
    const int fill = static_cast<int>(frac * kWidth + 0.5);
    std::fprintf(stderr, "\r%s [%.*s%*s] %lld/%lld %.1f/s ETA %.0fs %s\033[K", label_.c_str(), fill,
                 "############################", kWidth - fill, "", static_cast<long long>(done),
                 static_cast<long long>(total_), rate, eta, detail.c_str());
    std::fflush(stderr);
    return;
  }
  const int decile = static_cast<int>(frac * 10);
  const auto now = std::chrono::steady_clock::now();
  if (decile == last_decile_ && now - last_line_ < std::chrono::seconds(10)) return;
  last_decile_ = decile;
  last_line_ = now;
  std::fprintf(stderr, "%s: %lld/%lld (%.0f%%) %.1f/s ETA %.0fs %s\n", label_.c_str(),
               static_cast<long long>(done), static_cast<long long>(total_), 100 * frac, rate, eta,
               detail.c_str());
}

void Progress::finish(const std::string& detail) {
  if (quiet_) return;
  if (tty_) {
    update(done_, detail);
    std::fprintf(stderr, "\n");
  } else {
    std::fprintf(stderr, "%s: done %lld in %.1fs %s\n", label_.c_str(),
                 static_cast<long long>(done_), elapsed_s(), detail.c_str());
  }
}

}  // namespace calfree::engine
