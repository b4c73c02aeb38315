// calfree reach: one episode of the config's learner, from the home pose, and the database
// learns from it (issue 5, "The episode").
//
//   calfree reach [--config F] [--target X,Y,Z] [--db FILE] [--seed N] [--no-learn] [--json]
//                 [--trace FILE]
//
// --target places the ball (simulation); without it the arm reaches whatever target the
// cameras see. The samples the learner returns are added to the database and committed in one
// transaction (not with --no-learn; a learner that learns nothing returns none, and then no file
// is created).
// --json prints exactly {pattern, moves, observations, final_J, success, deviation_mm,
// tip_error_mm, message} (null for what is unknown; message: why not reached, e.g. "not seen at
// the start: target in camera A hidden behind the tool (..)"); --trace writes the tip locus and J
// of every observation as CSV. Exit status 0 when the episode succeeded, 1 when it did not, 2 for
// bad input (config, database file refused).
#include "commands.hpp"

#include <calfree/engine/episode.hpp>
#include <calfree/engine/runs.hpp>
#include <calfree/learning/database_file.hpp>

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

namespace calfree::cli {
namespace {

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

void write_trace(const std::string& path, const std::vector<TraceStep>& trace) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw UsageError("--trace: cannot write " + path);
  out << "index,time_s,action,complete,tip_x_mm,tip_y_mm,tip_z_mm,J_px,ax,ay,bx,by,ball_r_px\n";
  for (const TraceStep& t : trace) {
    out << fmt::format("{},{:.6f},{},{},{:.6f},{:.6f},{:.6f},", t.index, t.time_s, t.action,
                       t.complete ? 1 : 0, t.tip_mm.x(), t.tip_mm.y(), t.tip_mm.z());
    if (t.complete)
      out << fmt::format("{:.6f},{},{},{},{},{:.3f}\n", t.J, t.key.ax, t.key.ay, t.key.bx, t.key.by,
                         t.target_radius_px);
    else
      out << ",,,,,\n";
  }
  if (!out.flush()) throw std::runtime_error("--trace: writing " + path + " failed");
}

}  // namespace

void add_reach_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    std::string target, db_path, trace;
    std::uint64_t seed = 1;
    bool no_learn = false;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "reach", "Reach the target once with the config's learner; the database learns from it");
  add_config_options(*cmd, o->config);
  add_truth_option(*cmd, o->config);
  cmd->add_option("--target", o->target,
                  "place the ball at X,Y,Z mm, base frame (simulation); default: whatever target "
                  "the cameras see");
  cmd->add_option("--db", o->db_path, "database file (default: database.path)");
  cmd->add_option("--seed", o->seed, "seed of the episode's random draws")->capture_default_str();
  cmd->add_flag("--no-learn", o->no_learn, "leave the database as it is");
  cmd->add_flag("--json", o->json,
                "print {pattern, moves, observations, final_J, success, deviation_mm, "
                "tip_error_mm, message, truth}");
  cmd->add_option("--trace", o->trace, "write the tip locus and J of every step as CSV");
  cmd->callback([&runner, o] {
    runner = [o] {
      try {
        const std::optional<Vec3> target =
            o->target.empty() ? std::nullopt
                              : std::optional<Vec3>(parse_vec3(o->target, "--target"));
        auto setup = load_setup(o->config);
        if (!o->trace.empty()) check_output_file(o->trace, "--trace");
        const std::string path = engine::database_path(*setup, o->db_path);
        // the plugins first: one that cannot start leaves no database file; an existing file must
        // fit the config before anything moves
        engine::Session session = setup->make_session();
        Database db(setup->rig().grid);
        if (std::filesystem::exists(path)) db = engine::read_database(*setup, path);

        Rng rng(episode_seed(o->seed, 0));
        const engine::EpisodeRun run =
            engine::run_episode(*setup, session, db, rng, engine::fixed_target(target));
        const EpisodeResult& r = run.result;

        // what the learner returned is learned (a learner that learns nothing, database_only,
        // returns no samples and leaves no file behind)
        std::size_t stored = 0;
        if (!o->no_learn && !r.samples.empty()) {
          DatabaseFile file = engine::open_database(*setup, path);
          // stamp: one past the newest cell, so `updated` keeps counting episodes
          std::int64_t stamp = 0;
          for (const auto& [k, c] : db.sorted()) stamp = std::max(stamp, c.updated);
          ++stamp;
          std::set<Key> changed;
          for (const Sample& s : r.samples) {
            db.add(s, stamp);
            changed.insert(s.key);
          }
          std::vector<std::pair<Key, Cell>> cells;
          for (const Key& k : changed) cells.emplace_back(k, *db.find(k));
          const auto done = file.meta("reach_episodes");
          file.commit_cells(cells,
                            {{"reach_episodes", std::to_string(done ? std::stoll(*done) + 1 : 1)}});
          stored = r.samples.size();
        }
        if (!o->trace.empty()) write_trace(o->trace, run.trace);

        const std::string truth = engine::truth_source(session);
        if (o->json) {
          nlohmann::json j = {{"pattern", to_string(r.pattern)},
                              {"moves", r.moves},
                              {"observations", r.observations},
                              {"final_J", number_or_null(r.final_J)},
                              {"success", r.success},
                              {"deviation_mm", to_json(r.deviation_mm)},
                              {"tip_error_mm", number_or_null(r.tip_error_mm)},
                              {"message", r.message}};  // why not reached ("" when reached)
          j.update(truth_fields(truth));
          print_json(j);
        } else {
          auto count = [](int n, const char* what) {
            return fmt::format("{} {}{}", n, what, n == 1 ? "" : "s");
          };
          std::string line = fmt::format(
              "reach: {}, {} in {}, {}; final J {}; deviation ({:.1f}, {:.1f}, {:.1f}) mm",
              to_string(r.pattern), r.success ? "reached" : "not reached", count(r.moves, "move"),
              count(r.observations, "observation"),
              std::isfinite(r.final_J) ? fmt::format("{:.1f} px", r.final_J) : "-",
              r.deviation_mm.x(), r.deviation_mm.y(), r.deviation_mm.z());
          if (std::isfinite(r.tip_error_mm))
            line += fmt::format("; tip {:.1f} mm from the target", r.tip_error_mm);
          log_missing_truth("reach", truth);
          std::printf("%s", line.c_str());
          if (stored)
            std::printf("; %s stored in %s", count(static_cast<int>(stored), "sample").c_str(),
                        path.c_str());
          else if (!o->no_learn)
            std::printf("; nothing learned");
          if (!r.message.empty()) std::printf(" (%s)", r.message.c_str());
          std::printf("\n");
        }
        return r.success ? 0 : 1;
      } catch (const DatabaseRefused& e) {
        throw UsageError(e.what());
      }
    };
  });
}

}  // namespace calfree::cli
