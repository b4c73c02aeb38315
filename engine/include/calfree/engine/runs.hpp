// The long-running jobs: pretraining (parallel simulated episodes filling the database),
// evaluation on held-out targets, and the real-time tracking task of the paper's section V.
#pragma once

#include <calfree/engine/episode.hpp>
#include <calfree/engine/ranks.hpp>
#include <calfree/engine/setup.hpp>
#include <calfree/learning/database_file.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace calfree::engine {

// ---- pretraining ----

struct PretrainOptions {
  std::optional<std::int64_t> episodes;  // default: pretrain.episodes
  std::optional<int> threads;            // default: pretrain.threads (0 = every core)
  std::optional<std::uint64_t> seed;     // default: pretrain.seed
  std::string db_path;                   // default: database.path
  bool resume = false;                   // finish the interrupted run recorded in the database
  bool quiet = false;                    // no progress output
  // The processes sharing the run (`--mpi`: engine/ranks.hpp); null: this process alone. Every
  // rank calls pretrain() with the same setup and options; rank 0 alone opens the file, shows
  // progress and returns the run's figures (the others' summaries count nothing).
  Ranks* ranks = nullptr;
};

struct BatchStats {
  std::int64_t end = 0;  // episodes done after this batch (whole run)
  int hit = 0, neighbour = 0, cold = 0, miss = 0, failed = 0, success = 0;
  double mean_moves = 0;
  std::int64_t cells = 0;
};

struct PretrainSummary {
  std::int64_t episodes = 0;  // run by this call
  std::int64_t done = 0;      // episodes of the run recorded in the database
  std::int64_t target = 0;    // episodes the run is to reach
  std::int64_t cells = 0;
  double wall_s = 0, episodes_per_s = 0;
  std::int64_t hit = 0, neighbour = 0, cold = 0, miss = 0, failed = 0;
  bool interrupted = false;
  std::string fault;  // why the run stopped early: "robot fault: ..." or "device failure: ..."
  int threads = 1;    // per rank
  int ranks = 1;
  // Payload bytes of the run between the ranks, at rank 0: the episodes the others sent it, and
  // what it sent each of them (the database at the start, each batch's changed cells).
  std::int64_t bytes_to_lead = 0, bytes_from_lead = 0;
  std::int64_t remote_episodes = 0;  // episodes the other ranks ran (their bytes are above)
  std::int64_t batches = 0;          // batches merged by this call
  // Where the run's time went (docs/scale-out.md), in seconds: the episodes' own time summed
  // over every worker of every rank; rank 0's wall time running the batches (hand-out to the
  // last result in); and its time between batches (merge, broadcast, the ranks' agreement).
  double episode_s = 0, batches_s = 0, between_s = 0;
  std::vector<BatchStats> curve;
  // moves and episodes per pattern (hit, neighbour, cold), for mean moves per pattern
  std::array<std::pair<std::int64_t, std::int64_t>, 3> pattern_moves{};
  // episodes that reached the end condition, in all and per pattern (hit, neighbour, cold)
  std::int64_t converged = 0;
  std::array<std::int64_t, 3> pattern_converged{};
  std::int64_t db_moves = 0, db_moves_limited = 0;  // database moves; clamped or refused ones
  // The last episode of each pattern (by episode order), with its trace, for Fig. 10 / 11.
  std::vector<EpisodeRun> examples;
  // Fig. 11 plots J in the learner's J unit (learner.J_unit_px; 1: px) with its fixed end
  // condition (learner.stop_J, in those units) where it has one (stop_ball 0); NaN: none.
  double J_unit_px = 1;
  double stop_J = std::numeric_limits<double>::quiet_NaN();
};

// Runs episodes in batches on `threads` workers, each with its own Session. Within a batch,
// episodes read the database as it was at the start of the batch; results are merged in
// episode order and committed in one transaction per batch, so the same seed and config give
// the same database for any thread count. Stops after the current batch when `stop` is set.
PretrainSummary pretrain(const Setup& setup, const PretrainOptions& options,
                         const std::atomic<bool>& stop);

// ---- evaluation ----

struct EvalOptions {
  std::optional<std::int64_t> targets;  // default: eval.targets
  std::optional<std::uint64_t> seed;    // default: eval.seed
  std::optional<int> threads;           // default: pretrain.threads
  std::string db_path;                  // default: database.path
  bool quiet = false;
};

struct EvalRegion {
  std::string name;  // e.g. "near-left-low": the eighth of the targets box
  std::int64_t n = 0;
  double hit_rate = 0, neighbour_rate = 0, miss_rate = 0, mean_tip_error_mm = 0;
};

// After the first database move (the paper's single move) ...
struct EvalFirstMove {
  double success_rate = 0, mean_J = 0, mean_tip_error_mm = 0, p95_tip_error_mm = 0;
  double clamped_rate = 0;  // share of targets whose first move was clamped or refused
  // success among the exact hits alone (the paper: a datum moves the arm there at once); NaN
  // without hits
  double hit_success_rate = 0;
};
// ... and after at most eval.max_moves database moves.
struct EvalFinal {
  double success_rate = 0, mean_moves = 0, mean_J = 0, mean_tip_error_mm = 0, p95_tip_error_mm = 0;
};

struct EvalSummary {
  std::int64_t n = 0;
  double hit_rate = 0, neighbour_rate = 0, miss_rate = 0;
  // J and tip error after the first database move (as first_move); moves of the whole reach
  double mean_final_J = 0, mean_tip_error_mm = 0, p95_tip_error_mm = 0, mean_moves = 0;
  EvalFirstMove first_move;
  EvalFinal final;
  std::int64_t failed = 0;
  std::vector<EvalRegion> regions;
  std::string truth;  // where the tip errors come from (TrackSummary::truth)
  // The end condition the targets were judged by: the learner section's (database_only takes
  // its stop_J and stop_ball), with where each value came from: "learner.stop_J (FILE:LINE:COL)"
  // or "(--set learner.stop_J)", "learner.stop_J (the default of learner plugin 'spsa')", or
  // "database_only's default (...)" when the configured learner has no such key.
  double stop_J = 0, stop_ball = 0;
  std::string stop_J_from, stop_ball_from;
};

// Held-out targets (a seed stream distinct from pretraining's), each reached by database_only
// from the home pose with the learner section's search window and end condition, with at most
// eval.max_moves database moves.
EvalSummary evaluate(const Setup& setup, const Database& db, const EvalOptions& options);

// ---- peers on the same targets (`calfree compare`, docs/peers.md) ----

// The methods compare() knows, in report order: spsa_paper (spsa with the paper's c = 30 mm,
// alpha = 2 mm^2/px), spsa (tuned), neighbour_spsa, database_mean (database_only, the cell means,
// one move: the paper), database (database_only, the default answers with eval.max_moves - 1
// corrections), broyden (cold), broyden_seeded (its Jacobian from the database), calibrated (the
// oracle with the true cameras). Each runs with the config's learner keys where it has them.
const std::vector<std::string>& compare_methods();

struct CompareOptions {
  std::optional<std::int64_t> targets;  // default: eval.targets
  std::optional<std::uint64_t> seed;    // default: eval.seed (eval's held-out stream)
  std::optional<int> threads;           // default: pretrain.threads
  std::vector<std::string> methods;     // empty: all of compare_methods()
  bool quiet = false;
};

struct CompareMethod {
  std::string name;
  std::int64_t n = 0;
  double success_rate = 0;
  double median_moves = 0, p95_moves = 0, median_observations = 0;
  double mean_first_tip_error_mm = 0;  // after the first move (simulation truth)
  double mean_final_tip_error_mm = 0;
  double wall_s = 0;
  // per move k = 0, 1, ...: mean J over the targets (each episode's last J carried on after its
  // end) and the share of targets reached within k moves
  std::vector<double> mean_J_by_move, reached_by_move;
};

// Every method on the same held-out targets from home, the database unchanged (no method's
// samples are merged). Simulation only (the targets are placed).
std::vector<CompareMethod> compare(const Setup& setup, const Database& db,
                                   const CompareOptions& options);

// ---- tracking ----

struct TrackOptions {
  std::optional<double> duration_s;  // default: track.duration_s
  std::string db_path;               // default: database.path
  bool quiet = false;
  std::string save_frames_dir;  // both camera streams as PNG sequences (DIR/a_%06d.png, b_...)
  std::string record_dir;       // both camera streams as MJPEG videos (DIR/a.avi, b.avi)
  bool view = false;            // live window with both cameras, the grid, detections and J
};

struct TrackSample {
  double time_s = 0;
  Vec3 tip_mm = Vec3::Zero();
  Vec3 ball_mm = Vec3::Zero();  // simulation only (NaN elsewhere)
  double error_mm = 0;          // |tip - ball|, simulation only
  double J = 0;                 // NaN when the target was not seen
  char lookup = 'm';  // 'h' hit, 'n' neighbour, 's' the learner's streaming optimiser (on_miss:
                      // learner), 'm' miss, 'l' lost
};

struct TrackSummary {
  std::int64_t cycles = 0;
  double mean_error_mm = 0, p95_error_mm = 0, mean_J = 0, db_hit_rate = 0;
  std::int64_t clamped_goals = 0;  // database goals beyond robot.max_move_mm of the tip
  // Share of the cycles after the warm-up with the ball out of a camera; times the ball went out
  // of view, and came back into both (losses - recoveries = 1: lost at the end)
  double lost_fraction = 0;
  std::int64_t losses = 0, recoveries = 0;
  // Why those cycles lost the ball: per marker, camera and kind of reason (unseen_markers with
  // kinds only, e.g. "target in camera A hidden behind the tip marker"), the cycles it held in;
  // a cycle missing two markers counts under both, one whose observation the SDK refused (a
  // vision PluginFault) under "a vision plugin fault (an observation the SDK refused)".
  std::map<std::string, std::int64_t> lost_why;
  // Share of the cycles after the warm-up whose view was whole only with a tip marker filled in
  // from where a camera last saw it (track.remember_tip, engine/tip_memory.hpp): the marker
  // hidden behind the ball, mostly. Such a cycle is not lost, and a filled-in marker is not in
  // lost_why.
  double tip_remembered_fraction = 0;
  double loop_hz = 0;   // control cycles per second of robot time
  double cycle_ms = 0;  // wall-clock compute per cycle (observe, look up, command), median
  // New camera frames the loop got per second (the slower camera), and the median time between
  // the A and B frames of an observation, ms; NaN where the vision does not timestamp its frames
  // (Observation::frame_time_s: the simulated cameras).
  double camera_fps = std::numeric_limits<double>::quiet_NaN();
  double frame_skew_ms = std::numeric_limits<double>::quiet_NaN();
  double speed_mm_s = 0;
  // Where the error figures come from: "simulation" (the robot's scene), the truth.url, or
  // empty: nowhere (hardware without truth.url), and they are NaN.
  std::string truth;
  std::string fault;  // "robot fault: ...": the robot faulted, the loop stopped there
  std::vector<TrackSample> samples;
};

// The paper's section V: the ball moves along the configured trajectory; every control period
// the loop observes, looks the key up and streams the new goal to the robot without waiting.
TrackSummary track(const Setup& setup, const Database& db, const TrackOptions& options);

// Opens the database of a config for reading or learning: refuses a file made for another grid
// or camera rig.
// Opening logs a migration from an older schema.
DatabaseFile open_database(const Setup& setup, const std::string& path);
// The cells of an open database file, answering as the config's `database` section says.
Database load_database(const Setup& setup, const DatabaseFile& file);
// Reads an existing database for a config without writing to it (eval, track, reach): refuses a
// file made for another grid or rig; answers as the config's `database` section says.
Database read_database(const Setup& setup, const std::string& path);

// The q-quantile (0..1) of v by rank; NaN for none. mean_of: the mean; NaN for none.
double percentile(std::vector<double> v, double q);
double mean_of(const std::vector<double>& v);
std::string database_path(const Setup& setup, const std::string& override_path);

}  // namespace calfree::engine
