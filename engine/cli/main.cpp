// calfree: calibration-free hand-eye robot control via a database.
#include "commands.hpp"

#include <calfree/engine/loader.hpp>
#include <calfree/engine/ranks.hpp>
#include <calfree/learning/database_file.hpp>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>

#ifndef CALFREE_VERSION
#define CALFREE_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  using namespace calfree;
  spdlog::set_default_logger(spdlog::stderr_color_mt("calfree"));
  spdlog::set_pattern("[%l] %v");

  CLI::App app{
      "calfree: calibration-free hand-eye robot control via a database of 2-D image "
      "cells (Robot Control Using 2D Visual Information Via Database)"};
  app.set_version_flag("--version", "calfree " CALFREE_VERSION);
  std::string level = "info";
  app.add_option("--log-level", level, "log level")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  app.require_subcommand(1);

  cli::Runner runner;
  cli::add_plugins_command(app, runner);
  cli::add_check_command(app, runner);
  cli::add_move_command(app, runner);
  cli::add_reach_command(app, runner);
  cli::add_compare_command(app, runner);
  cli::add_reference_command(app, runner);
  cli::add_pretrain_command(app, runner);
  cli::add_eval_command(app, runner);
  cli::add_track_command(app, runner);
  cli::add_db_command(app, runner);
  cli::add_twin_command(app, runner);
  cli::add_conformance_command(app, runner);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  spdlog::set_level(spdlog::level::from_str(level));
  if (!runner) return 0;
  try {
    return runner();
  } catch (const engine::RanksStopped& e) {
    return e.code();  // another rank failed; rank 0 says why
  } catch (...) {
    const engine::ErrorExit e = engine::error_exit(std::current_exception());
    std::fprintf(stderr, "%s\n", e.text.c_str());
    return e.code;
  }
}
