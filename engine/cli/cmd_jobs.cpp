// calfree pretrain | eval | track: the jobs of the main workflow (engine/runs.hpp).
#include "commands.hpp"

#include <calfree/engine/report.hpp>
#include <calfree/engine/runs.hpp>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>

namespace calfree::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }

nlohmann::json finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

void add_pretrain_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    engine::PretrainOptions run;
    std::int64_t episodes = 0, seed = -1;
    int threads = -1;
    bool json = false;
    std::string report;
    bool no_report = false;
    bool mpi = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd =
      app.add_subcommand("pretrain",
                         "Fill the database from simulated episodes on every core (reproducible, "
                         "interruptible with Ctrl-C, resumable)");
  add_config_options(*cmd, o->config);
  cmd->add_option("-n,--episodes", o->episodes, "episodes to run (default: pretrain.episodes)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1'000'000'000'000}));
  add_threads_option(*cmd, o->threads, " (default: pretrain.threads)");
  add_seed_option(*cmd, o->seed, "run seed (default: pretrain.seed)");
  add_db_option(*cmd, o->run.db_path);
  cmd->add_flag("--resume", o->run.resume,
                "finish the interrupted run recorded in the database (same seed and episodes)");
  cmd->add_flag("--json", o->json,
                "print {episodes, cells, wall_s, episodes_per_s, threads, ranks, hit, neighbour, "
                "cold, failed, ...}");
  add_report_options(*cmd, o->report, o->no_report);
  cmd->add_flag("--mpi", o->mpi,
                "share the run between the processes of an MPI launch (mpirun -np N calfree "
                "pretrain --mpi ...): the same database as one process; docs/scale-out.md");
  cmd->callback([&runner, o] {
    runner = [o] {
      std::unique_ptr<engine::Ranks> ranks = o->mpi ? engine::mpi_world() : nullptr;
      if (const int n = engine::launched_ranks(); !ranks && n > 1)
        throw UsageError("pretrain: started by an MPI launcher as one of " + std::to_string(n) +
                         " processes, without --mpi: each would run the whole pretraining on "
                         "the same file; add --mpi to share the run between them");
      const bool lead = !ranks || ranks->lead();
      if (!lead) spdlog::set_level(spdlog::level::off);  // rank 0 alone logs
      std::shared_ptr<const engine::Setup> setup;
      std::string report;
      auto prepare = [&] {
        setup = load_setup(o->config);
        if (!o->no_report && lead) report = report_dir(*setup, o->report);
      };
      if (ranks)
        ranks->agree(prepare);
      else
        prepare();
      if (o->episodes > 0) o->run.episodes = o->episodes;
      if (o->threads >= 0) o->run.threads = o->threads;
      if (o->seed >= 0) o->run.seed = static_cast<std::uint64_t>(o->seed);
      o->run.quiet = false;
      o->run.ranks = ranks.get();
      std::signal(SIGINT, on_stop_signal);
      std::signal(SIGTERM, on_stop_signal);
      const auto s = engine::pretrain(*setup, o->run, g_stop);
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      if (!lead) return 0;  // rank 0 reports the run
      if (!o->no_report) {
        const std::string path = engine::database_path(*setup, o->run.db_path);
        const Database db = DatabaseFile::open_existing(path).load();
        for (const auto& f : engine::write_pretrain_report(report, s, db))
          spdlog::info("wrote {}", f);
      }
      nlohmann::json mean_moves, converged_rate;
      const char* names[3] = {"hit", "neighbour", "cold"};
      for (std::size_t i = 0; i < 3; ++i) {
        const auto [m, n] = s.pattern_moves[i];
        const double episodes = static_cast<double>(n);
        mean_moves[names[i]] =
            n ? nlohmann::json(static_cast<double>(m) / episodes) : nlohmann::json();
        converged_rate[names[i]] =
            n ? nlohmann::json(static_cast<double>(s.pattern_converged[i]) / episodes)
              : nlohmann::json();
      }
      if (o->json) {
        print_json({{"episodes", s.episodes},
                    {"episodes_done", s.done},
                    {"cells", s.cells},
                    {"wall_s", s.wall_s},
                    {"episodes_per_s", s.episodes_per_s},
                    {"threads", s.threads},
                    {"ranks", s.ranks},
                    {"bytes_to_rank0", s.bytes_to_lead},
                    {"bytes_from_rank0", s.bytes_from_lead},
                    {"remote_episodes", s.remote_episodes},
                    {"batches", s.batches},
                    {"time_s",
                     {{"episodes", s.episode_s},
                      {"batches", s.batches_s},
                      {"between_batches", s.between_s}}},
                    {"hit", s.hit},
                    {"neighbour", s.neighbour},
                    {"cold", s.cold},
                    {"failed", s.failed},
                    {"converged", s.converged},
                    {"converged_rate", converged_rate},
                    {"mean_moves", mean_moves},
                    {"db_moves", s.db_moves},
                    {"db_moves_clamped", s.db_moves_limited},
                    {"interrupted", s.interrupted}});
      } else {
        std::printf(
            "pretrain: %lld episodes in %.1f s (%.1f/s, %s%d threads): %lld cells; hit %lld, "
            "neighbour %lld, cold %lld, failed %lld; %lld converged; %lld of %lld database moves "
            "clamped%s\n",
            static_cast<long long>(s.episodes), s.wall_s, s.episodes_per_s,
            s.ranks > 1 ? (std::to_string(s.ranks) + " ranks x ").c_str() : "", s.threads,
            static_cast<long long>(s.cells), static_cast<long long>(s.hit),
            static_cast<long long>(s.neighbour), static_cast<long long>(s.cold),
            static_cast<long long>(s.failed), static_cast<long long>(s.converged),
            static_cast<long long>(s.db_moves_limited), static_cast<long long>(s.db_moves),
            s.interrupted ? " (interrupted: continue with --resume)" : "");
      }
      if (!s.fault.empty()) {
        std::fprintf(stderr,
                     "calfree: %s; pretraining stopped after %lld episodes, "
                     "all committed\n",
                     s.fault.c_str(), static_cast<long long>(s.done));
        return 1;
      }
      return s.interrupted ? 130 : 0;
    };
  });
}

void add_eval_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    engine::EvalOptions run;
    std::int64_t targets = 0, seed = -1;
    int threads = -1;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "eval",
      "Rate a database on held-out targets: each reached from the home pose by the database alone "
      "(the configured learner's DatabaseReacher: its search window, at most eval.max_moves "
      "database moves), judged by the learner's end condition, learner.stop_J and "
      "learner.stop_ball; the first line of the text and the JSON's end_condition say which "
      "values and where each came from");
  add_config_options(*cmd, o->config);
  add_truth_option(*cmd, o->config);
  add_db_option(*cmd, o->run.db_path);
  cmd->add_option("-n,--targets", o->targets, "held-out targets (default: eval.targets)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1'000'000'000}));
  add_seed_option(*cmd, o->seed, "seed of the targets (default: eval.seed)");
  add_threads_option(*cmd, o->threads, "");
  cmd->add_flag("--json", o->json, "print the report as JSON");
  cmd->callback([&runner, o] {
    runner = [o] {
      auto setup = load_setup(o->config);
      if (o->targets > 0) o->run.targets = o->targets;
      if (o->seed >= 0) o->run.seed = static_cast<std::uint64_t>(o->seed);
      if (o->threads >= 0) o->run.threads = o->threads;
      const std::string path = engine::database_path(*setup, o->run.db_path);
      const Database db = engine::read_database(*setup, path);
      const auto s = engine::evaluate(*setup, db, o->run);
      if (o->json) {
        nlohmann::json regions = nlohmann::json::array();
        for (const auto& r : s.regions)
          regions.push_back({{"region", r.name},
                             {"targets", r.n},
                             {"hit_rate", r.hit_rate},
                             {"neighbour_rate", r.neighbour_rate},
                             {"miss_rate", r.miss_rate},
                             {"mean_tip_error_mm", finite(r.mean_tip_error_mm)}});
        nlohmann::json j = {{"targets", s.n},
                            {"hit_rate", s.hit_rate},
                            {"neighbour_rate", s.neighbour_rate},
                            {"miss_rate", s.miss_rate},
                            {"mean_final_J", finite(s.mean_final_J)},
                            {"mean_tip_error_mm", finite(s.mean_tip_error_mm)},
                            {"p95_tip_error_mm", finite(s.p95_tip_error_mm)},
                            {"mean_moves", s.mean_moves},
                            {"failed", s.failed},
                            {"first_move",
                             {{"success_rate", s.first_move.success_rate},
                              {"mean_J", finite(s.first_move.mean_J)},
                              {"mean_tip_error_mm", finite(s.first_move.mean_tip_error_mm)},
                              {"p95_tip_error_mm", finite(s.first_move.p95_tip_error_mm)},
                              {"clamped_rate", s.first_move.clamped_rate},
                              {"hit_success_rate", finite(s.first_move.hit_success_rate)}}},
                            {"final",
                             {{"success_rate", s.final.success_rate},
                              {"mean_moves", s.final.mean_moves},
                              {"mean_J", finite(s.final.mean_J)},
                              {"mean_tip_error_mm", finite(s.final.mean_tip_error_mm)},
                              {"p95_tip_error_mm", finite(s.final.p95_tip_error_mm)}}},
                            {"regions", regions}};
        j["end_condition"] = {{"stop_J", s.stop_J},
                              {"stop_J_from", s.stop_J_from},
                              {"stop_ball", s.stop_ball},
                              {"stop_ball_from", s.stop_ball_from}};
        j.update(truth_fields(s.truth));
        print_json(j);
      } else {
        log_missing_truth("eval", s.truth);
        std::printf(
            "eval: success is J < %g x (r_A + r_B) where the ball's radii are known, "
            "else J < %g px (stop_ball from %s, stop_J from %s)\n",
            s.stop_ball, s.stop_J, s.stop_ball_from.c_str(), s.stop_J_from.c_str());
        std::printf(
            "eval: %lld held-out targets: hit %.1f%%, neighbour %.1f%%, miss %.1f%%\n"
            "  first move: success %.1f%%, J %.1f px, tip error mean %.1f mm, p95 %.1f mm, "
            "clamped %.1f%%\n"
            "  final:      success %.1f%% in %.2f moves, J %.1f px, tip error mean %.1f mm, "
            "p95 %.1f mm\n",
            static_cast<long long>(s.n), 100 * s.hit_rate, 100 * s.neighbour_rate,
            100 * s.miss_rate, 100 * s.first_move.success_rate, s.first_move.mean_J,
            s.first_move.mean_tip_error_mm, s.first_move.p95_tip_error_mm,
            100 * s.first_move.clamped_rate, 100 * s.final.success_rate, s.final.mean_moves,
            s.final.mean_J, s.final.mean_tip_error_mm, s.final.p95_tip_error_mm);
        for (const auto& r : s.regions)
          std::printf(
              "  %-16s %4lld targets: hit %5.1f%%  neighbour %5.1f%%  miss %5.1f%%  "
              "error %.1f mm\n",
              r.name.c_str(), static_cast<long long>(r.n), 100 * r.hit_rate, 100 * r.neighbour_rate,
              100 * r.miss_rate, r.mean_tip_error_mm);
      }
      return 0;
    };
  });
}

void add_track_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    engine::TrackOptions run;
    double duration = 0;
    bool json = false;
    std::string report;
    bool no_report = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "track", "The paper's real-time task: the tip pursues a moving red ball from the database");
  add_config_options(*cmd, o->config);
  add_truth_option(*cmd, o->config);
  add_db_option(*cmd, o->run.db_path);
  cmd->add_option("-d,--duration", o->duration, "seconds of robot time (default: track.duration_s)")
      ->check(CLI::Range(0.01, 1e6));
  cmd->add_flag(
      "--json", o->json,
      "print {mean_error_mm, p95_error_mm, mean_J, db_hit_rate, lost_fraction, "
      "recoveries, lost_why (cycles per marker, camera and reason), tip_remembered_fraction "
      "(cycles whole only with a tip marker from track.remember_tip), loop_hz, cycle_ms, "
      "camera_fps, frame_skew_ms, truth, ...}");
  add_report_options(*cmd, o->report, o->no_report);
  cmd->add_option("--save-frames", o->run.save_frames_dir,
                  "write both camera streams as PNG sequences into DIR (a_%06d.png, b_...); "
                  "replay them with `vision: {plugin: captured, sources: [DIR/a_%06d.png, ...]}`");
  cmd->add_option("--record", o->run.record_dir,
                  "write both camera streams as MJPEG videos into DIR (a.avi, b.avi)");
  cmd->add_flag("--view", o->run.view,
                "live window: both cameras, the grid, the detections and J (skipped with a "
                "message where there is no display)");
  cmd->callback([&runner, o] {
    runner = [o] {
      auto setup = load_setup(o->config);
      const std::string report = o->no_report ? "" : report_dir(*setup, o->report);
      if (!o->run.save_frames_dir.empty())
        check_output_dir(o->run.save_frames_dir, "--save-frames");
      if (!o->run.record_dir.empty()) check_output_dir(o->run.record_dir, "--record");
      if (o->duration > 0) o->run.duration_s = o->duration;
      const std::string path = engine::database_path(*setup, o->run.db_path);
      // tracking only reads: a missing file is not created (on_miss: learner can start from
      // nothing, so it is no error, but it is worth a word)
      Database db(setup->rig().grid);
      if (std::filesystem::exists(path))
        db = engine::read_database(*setup, path);
      else
        spdlog::warn("{}: no such database file; tracking from an empty database", path);
      const auto s = engine::track(*setup, db, o->run);
      if (!o->no_report)
        for (const auto& f : engine::write_track_report(report, s)) spdlog::info("wrote {}", f);
      if (o->json) {
        nlohmann::json j = {{"cycles", s.cycles},
                            {"mean_error_mm", finite(s.mean_error_mm)},
                            {"p95_error_mm", finite(s.p95_error_mm)},
                            {"mean_J", finite(s.mean_J)},
                            {"db_hit_rate", s.db_hit_rate},
                            {"clamped_goals", s.clamped_goals},
                            {"lost_fraction", s.lost_fraction},
                            {"losses", s.losses},
                            {"recoveries", s.recoveries},
                            {"lost_why", s.lost_why},
                            {"tip_remembered_fraction", s.tip_remembered_fraction},
                            {"loop_hz", s.loop_hz},
                            {"cycle_ms", s.cycle_ms},
                            {"camera_fps", finite(s.camera_fps)},
                            {"frame_skew_ms", finite(s.frame_skew_ms)},
                            {"ball_speed_mm_s", s.speed_mm_s}};
        j.update(truth_fields(s.truth));
        print_json(j);
      } else {
        log_missing_truth("track", s.truth);
        std::printf(
            "track: %lld cycles at %.0f Hz: tip-to-ball error mean %.1f mm, p95 %.1f mm; "
            "J %.1f px; database hits %.1f%%; ball out of a camera %.1f%% of the time "
            "(%lld losses, %lld recovered); %.3f ms compute per cycle\n",
            static_cast<long long>(s.cycles), s.loop_hz, s.mean_error_mm, s.p95_error_mm, s.mean_J,
            100 * s.db_hit_rate, 100 * s.lost_fraction, static_cast<long long>(s.losses),
            static_cast<long long>(s.recoveries), s.cycle_ms);
        // why the ball was out of view, the commonest first
        std::vector<std::pair<std::int64_t, std::string>> why;
        for (const auto& [k, n] : s.lost_why) why.emplace_back(n, k);
        std::sort(why.begin(), why.end(), std::greater<>());
        std::string line;
        for (const auto& [n, k] : why)
          line += (line.empty() ? "" : ", ") + std::to_string(n) + " cycles " + k;
        if (!line.empty()) std::printf("track: lost: %s\n", line.c_str());
      }
      if (!s.fault.empty()) {
        std::fprintf(stderr, "calfree: %s; tracking stopped after %lld cycles\n", s.fault.c_str(),
                     static_cast<long long>(s.cycles));
        return 1;
      }
      return 0;
    };
  });
}

}  // namespace calfree::cli
