// The subcommands of the calfree program. Each lives in its own cmd_NAME.cpp and registers
// itself with add_NAME_command(app, runner): when the user picks it, its callback stores the
// work in `runner`, which main() runs inside the one place that turns errors into exit codes:
//   0 success; 1 a runtime failure (device, camera, episode); 2 bad input (config, plugin,
//   database file, command-line arguments).
#pragma once

#include <calfree/engine/setup.hpp>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace calfree::cli {

using Runner = std::function<int()>;

// --config FILE and --set KEY=VALUE, shared by every command that reads a config.
struct ConfigOptions {
  std::string config;  // empty: the embedded default (configs/sim.yaml)
  std::vector<std::string> sets;
};
void add_config_options(CLI::App& cmd, ConfigOptions& options);
std::shared_ptr<const engine::Setup> load_setup(const ConfigOptions& options);

// Bad input found while running a command (a file it cannot use, conflicting flags): exit 2,
// "calfree: <what>" (engine::error_exit, as any ConfigError).
class UsageError : public ConfigError {
 public:
  explicit UsageError(const std::string& what) : ConfigError("calfree: " + what) {}
};

// Checked before a command moves a robot or writes anything, so that a path it cannot write
// fails the command at once (UsageError naming `option`) instead of after the work: a folder
// is made if need be and must take a file; a file must be writable, or creatable in a folder
// that exists (it is not left behind).
void check_output_dir(const std::string& path, const std::string& option);
void check_output_file(const std::string& path, const std::string& option);

// The report folder, --report or else report.dir; checked (check_output_dir) before the job's
// first move.
std::string report_dir(const engine::Setup& setup, const std::string& flag);

// The options the jobs (pretrain, eval, track, compare) share.
void add_db_option(CLI::App& cmd, std::string& path);
void add_threads_option(CLI::App& cmd, int& threads, const std::string& fallback);
void add_seed_option(CLI::App& cmd, std::int64_t& seed, const std::string& what);
void add_report_options(CLI::App& cmd, std::string& dir, bool& none);

// --truth URL: shorthand for --set truth.url=URL (reach, eval, track: their error figures off
// simulation). truth_fields: {"truth": source or null} and, when null, {"truth_note": why the
// error figures are null}, for the --json of those commands; log_missing_truth logs the same
// note for their text output (nothing when there is a source).
void add_truth_option(CLI::App& cmd, ConfigOptions& config);
nlohmann::json truth_fields(const std::string& source);
void log_missing_truth(const std::string& command, const std::string& source);

// A key's allowed values as the reference prints them: "0.05 .. 0.99" (numbers as written),
// "-inf .. 10", "clamp, refuse"; "" for any.
std::string range_text(const ParamSpec& spec);

// Prints JSON on stdout, two-space indented, with a final newline.
void print_json(const nlohmann::json& j);

// "X,Y,Z" in mm, or UsageError naming the option.
Vec3 parse_vec3(const std::string& text, const std::string& option);
nlohmann::json to_json(const Vec3& v);

void add_plugins_command(CLI::App& app, Runner& runner);
void add_check_command(CLI::App& app, Runner& runner);
void add_move_command(CLI::App& app, Runner& runner);
void add_reference_command(CLI::App& app, Runner& runner);
void add_pretrain_command(CLI::App& app, Runner& runner);
void add_eval_command(CLI::App& app, Runner& runner);
void add_track_command(CLI::App& app, Runner& runner);
void add_twin_command(CLI::App& app, Runner& runner);
void add_db_command(CLI::App& app, Runner& runner);
void add_reach_command(CLI::App& app, Runner& runner);
void add_compare_command(CLI::App& app, Runner& runner);
void add_conformance_command(CLI::App& app, Runner& runner);

}  // namespace calfree::cli
