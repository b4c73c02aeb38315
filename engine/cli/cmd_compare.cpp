// calfree compare: calfree's methods and their peers on the same held-out targets (issue 17,
// docs/peers.md).
//
//   calfree compare [--config F] [-n N] [--db F] [--seed S] [-t T] [--methods a,b,...] [--json]
//                   [--report DIR | --no-report]
//
// Every method reaches eval's held-out targets from home with the database unchanged; --json
// prints {"methods": [{name, success_rate, median_moves, p95_moves, median_observations,
// mean_first_tip_error_mm, mean_final_tip_error_mm, wall_s}]}; the report is compare.png (J
// against moves per method, and the share reached) and compare.csv. Simulation only.
#include "commands.hpp"

#include <calfree/engine/report.hpp>
#include <calfree/engine/runs.hpp>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace calfree::cli {

void add_compare_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    engine::CompareOptions run;
    std::string db_path, report, methods;
    std::int64_t targets = 0, seed = -1;
    int threads = -1;
    bool json = false, no_report = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "compare",
      "calfree's methods and their peers (SPSA with the paper's gains, Broyden visual servoing, "
      "a calibrated oracle) on the same held-out targets, the database unchanged");
  add_config_options(*cmd, o->config);
  add_db_option(*cmd, o->db_path);
  cmd->add_option("-n,--targets", o->targets, "held-out targets (default: eval.targets)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1'000'000'000}));
  add_seed_option(*cmd, o->seed, "seed of the targets (default: eval.seed)");
  add_threads_option(*cmd, o->threads, "");
  cmd->add_option("--methods", o->methods,
                  fmt::format("comma-separated subset of {} (default: all)",
                              fmt::join(engine::compare_methods(), ", ")));
  cmd->add_flag("--json", o->json, "print {methods: [{name, success_rate, median_moves, ...}]}");
  add_report_options(*cmd, o->report, o->no_report);
  cmd->callback([&runner, o] {
    runner = [o] {
      auto setup = load_setup(o->config);
      const std::string report = o->no_report ? "" : report_dir(*setup, o->report);
      if (o->targets > 0) o->run.targets = o->targets;
      if (o->seed >= 0) o->run.seed = static_cast<std::uint64_t>(o->seed);
      if (o->threads >= 0) o->run.threads = o->threads;
      if (!o->methods.empty()) {
        std::stringstream list(o->methods);
        for (std::string m; std::getline(list, m, ',');) o->run.methods.push_back(m);
      }
      const std::string path = engine::database_path(*setup, o->db_path);
      Database db(setup->rig().grid);
      if (std::filesystem::exists(path))
        db = engine::read_database(*setup, path);
      else
        spdlog::warn("{}: no such database file; the database methods have nothing to answer from",
                     path);
      const auto methods = engine::compare(*setup, db, o->run);
      if (!report.empty())
        for (const auto& f : engine::write_compare_report(report, methods))
          spdlog::info("wrote {}", f);
      auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
      if (o->json) {
        nlohmann::json list = nlohmann::json::array();
        for (const auto& m : methods)
          list.push_back({{"name", m.name},
                          {"targets", m.n},
                          {"success_rate", m.success_rate},
                          {"median_moves", num(m.median_moves)},
                          {"p95_moves", num(m.p95_moves)},
                          {"median_observations", num(m.median_observations)},
                          {"mean_first_tip_error_mm", num(m.mean_first_tip_error_mm)},
                          {"mean_final_tip_error_mm", num(m.mean_final_tip_error_mm)},
                          {"wall_s", m.wall_s}});
        print_json({{"methods", list}});
      } else {
        std::printf("%-15s %8s %8s %6s %9s %11s %11s %7s\n", "method", "success", "median", "p95",
                    "median", "first tip", "final tip", "wall");
        std::printf("%-15s %8s %8s %6s %9s %11s %11s %7s\n", "", "", "moves", "moves", "observ.",
                    "error mm", "error mm", "s");
        for (const auto& m : methods)
          std::printf("%-15s %7.1f%% %8.1f %6.1f %9.1f %11.1f %11.1f %7.2f\n", m.name.c_str(),
                      100 * m.success_rate, m.median_moves, m.p95_moves, m.median_observations,
                      m.mean_first_tip_error_mm, m.mean_final_tip_error_mm, m.wall_s);
      }
      return 0;
    };
  });
}

}  // namespace calfree::cli
