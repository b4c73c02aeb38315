#include "commands.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

namespace calfree::cli {

void add_config_options(CLI::App& cmd, ConfigOptions& options) {
  cmd.add_option("-c,--config", options.config,
                 "config file (YAML); default: the embedded configs/sim.yaml");
  cmd.add_option("--set", options.sets,
                 "override a config key, KEY=VALUE in YAML syntax (repeatable), e.g. "
                 "--set robot.dynamics=full")
      ->type_name("KEY=VALUE");
}

std::shared_ptr<const engine::Setup> load_setup(const ConfigOptions& options) {
  return engine::Setup::load(options.config, options.sets);
}

// Permission bits say little to root (access() grants it /proc), so both checks write: a
// probe file made and removed at once.
void check_output_dir(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  if (path.empty()) throw UsageError(option + ": an empty path");
  std::error_code ec;
  // the folders this check makes, deepest first: removed again, the job makes them when it writes
  std::vector<fs::path> made;
  for (fs::path p = fs::absolute(path); !p.empty() && !fs::exists(fs::symlink_status(p, ec));
       p = p.parent_path()) {
    made.push_back(p);
    if (p == p.parent_path()) break;
  }
  auto remove_made = [&] {
    for (const auto& d : made) fs::remove(d, ec);
  };
  fs::create_directories(path, ec);
  if (ec) {
    const std::string why = ec.message();
    remove_made();
    throw UsageError(option + ": cannot make the folder " + path + ": " + why);
  }
  std::string probe = (fs::path(path) / ".calfree-probe-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  const int err = errno;
  if (fd >= 0) {
    ::close(fd);
    ::unlink(probe.c_str());
  }
  remove_made();
  if (fd < 0) throw UsageError(option + ": cannot write into " + path + ": " + std::strerror(err));
}

void check_output_file(const std::string& path, const std::string& option) {
  if (path.empty()) throw UsageError(option + ": an empty path");
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw UsageError(option + ": " + path + " is a folder");
  const bool existed = std::filesystem::exists(path, ec);
  const int fd =
      ::open(path.c_str(), O_WRONLY | O_CLOEXEC | (existed ? 0 : O_CREAT | O_EXCL), 0644);
  if (fd < 0) throw UsageError(option + ": cannot write " + path + ": " + std::strerror(errno));
  ::close(fd);
  if (!existed) ::unlink(path.c_str());
}

std::string range_text(const ParamSpec& spec) {
  std::string range;
  if (!spec.choices.empty()) {
    for (const auto& c : spec.choices) range += (range.empty() ? "" : ", ") + c;
  } else if (std::isfinite(spec.min) || std::isfinite(spec.max)) {
    // the shortest text that reads back as the number: 0.05, not 0.050000
    auto text = [](double x, const char* none) {
      return std::isfinite(x) ? fmt::format("{}", x) : std::string(none);
    };
    range = text(spec.min, "-inf") + " .. " + text(spec.max, "inf");
  }
  return range;
}

// Bytes that are not UTF-8 (a Latin-1 file name, a meta value of a foreign file) print as U+FFFD
// instead of aborting the command with nlohmann's type_error.
void print_json(const nlohmann::json& j) {
  std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
}

// The report folder, --report or else report.dir; checked before the job's first move.
std::string report_dir(const engine::Setup& setup, const std::string& flag) {
  const std::string dir = flag.empty() ? setup.section<engine::ReportSection>().dir : flag;
  check_output_dir(dir, flag.empty() ? "report.dir" : "--report");
  return dir;
}

// The options the jobs share. Ranges are spelt out: CLI11's PositiveNumber names DBL_MAX in
// its message, all 309 digits of it.
void add_db_option(CLI::App& cmd, std::string& path) {
  cmd.add_option("--db", path, "database file (default: database.path)");
}
void add_threads_option(CLI::App& cmd, int& threads, const std::string& fallback) {
  cmd.add_option("-t,--threads", threads, "worker threads, 0 = every core" + fallback)
      ->check(CLI::Range(0, 4096));
}
void add_seed_option(CLI::App& cmd, std::int64_t& seed, const std::string& what) {
  cmd.add_option("--seed", seed, what)
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{9'000'000'000'000'000}));
}
void add_report_options(CLI::App& cmd, std::string& dir, bool& none) {
  cmd.add_option("--report", dir, "folder for figures and traces (default: report.dir)");
  cmd.add_flag("--no-report", none, "write no figures");
}

void add_truth_option(CLI::App& cmd, ConfigOptions& config) {
  cmd.add_option_function<std::string>(
      "--truth", [&config](const std::string& url) { config.sets.push_back("truth.url=" + url); },
      "ground truth of tip and ball for the error figures off simulation, e.g. "
      "http://127.0.0.1:8090/truth of `calfree twin` (sets truth.url)");
}

namespace {
constexpr const char* kNoTruth =
    "no ground truth off simulation: the error figures are unknown; give --truth URL "
    "(`calfree twin` serves http://HOST:PORT/truth) or truth.url";
}  // namespace

nlohmann::json truth_fields(const std::string& source) {
  if (source.empty()) return {{"truth", nullptr}, {"truth_note", kNoTruth}};
  return {{"truth", source}};
}

void log_missing_truth(const std::string& command, const std::string& source) {
  if (source.empty()) spdlog::info("{}: {}", command, kNoTruth);
}

}  // namespace calfree::cli
