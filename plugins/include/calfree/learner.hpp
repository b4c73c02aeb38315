// The learner plugin kind: a strategy that runs one reaching episode through the Environment,
// reading the database and returning the samples it learned. Strategies: spsa,
// neighbour_spsa (the paper's three movement patterns), database_only (real time).
//
// Learners never write the database: they return samples, and the engine merges them (in
// episode order, so pretraining is reproducible for any thread count).
//
// Thread rules: one Learner per worker; run() may be called many times, one episode at a time.
// Factories may run in several worker threads at once; learners on different workers read the
// same Database at once (const: it is not written during a batch).
//
// What the engine calls when: the factory once per session; run() once per episode, from that
// worker's thread, after the engine has homed the robot and placed the target. run() blocks
// for the whole episode (it moves the robot). Units: moves mm in the robot base frame, J px.
//
// Enforced (Learner::run() over the backend's do_run(), for every learner): the result's
// pattern is one Pattern names; deviation_mm is finite; final_J, tip_error_mm and first_move's J
// and tip_error_mm are NaN (unknown) or finite and >= 0; db_moves >= 0 and 0 <= db_moves_limited
// <= db_moves; every sample has a finite deviation_mm, a finite final_J >= 0, finite offsets_px
// where has_offsets, and a key an image of the Environment's grid can produce (|ax|, |bx| <=
// cols, |ay|, |by| <= rows). A result that breaks this throws PluginFault (types.hpp): the engine
// fails the episode, nothing of it reaches the database, and the job goes on.
//
// Capabilities. Besides episodes, the engine asks two things of a learner, each through an
// interface below that the learner hands out when it has it (never by the plugin's name, never
// by reading another plugin's keys):
// - DatabaseReacher (Learner::database_reacher()): reach a target from the database alone,
//   learning nothing, by this learner's end condition and search window. `calfree eval` rates a
//   database with it; a learner without it cannot be used for eval (one error line says so).
// - StreamingOptimiser (Learner::streaming_optimiser()): an optimiser that takes its steps one
//   control cycle at a time, without blocking, for `calfree track` where the database has no
//   answer (track.on_miss: learner).
//
// Keys the engine reads by name, where a learner's section declares them (only to report the
// end condition: eval's end_condition, the pretraining summary): stop_J (J units), J_unit_px (px)
// and stop_ball. A learner judged by another rule simply has none; eval then says so.
#pragma once

#include <calfree/database.hpp>
#include <calfree/environment.hpp>
#include <calfree/types.hpp>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace calfree {

// The movement pattern an episode used (paper section IV-B, Fig. 7 and 10).
enum class Pattern {
  Hit,        // a datum for the key: moved by it
  Neighbour,  // a datum in the search area: moved by it, then SPSA
  Cold,       // no datum near: SPSA from the start
  Miss        // database_only found nothing and did not move
};
const char* to_string(Pattern pattern);

// The episode's first database move and the view after it (patterns hit and neighbour): what the
// paper's Fig. 11 shows at the moment of the move.
struct FirstMove {
  bool made = false;     // a database move was made
  bool success = false;  // the view after it met the end condition
  bool limited = false;  // the robot did not make it as commanded (clamped, refused, ...)
  double J = std::numeric_limits<double>::quiet_NaN();             // px (NaN: target not seen)
  double tip_error_mm = std::numeric_limits<double>::quiet_NaN();  // simulation only
};

struct EpisodeResult {
  Pattern pattern = Pattern::Cold;
  bool success = false;  // final J under the learner's stop_J
  int moves = 0;
  int observations = 0;
  double final_J = std::numeric_limits<double>::quiet_NaN();  // px
  Vec3 deviation_mm = Vec3::Zero();  // tip move from the start to the end of the episode
  double tip_error_mm = std::numeric_limits<double>::quiet_NaN();  // simulation only
  FirstMove first_move;
  int db_moves = 0;             // moves by a database answer (the first and its corrections)
  int db_moves_limited = 0;     // of those, made other than commanded (clamped, refused, ...)
  std::vector<Sample> samples;  // what the database should learn (empty for database_only)
  std::string message;          // why it failed, when it did
};

// Reaching from the database alone (a capability, above).
class DatabaseReacher {
 public:
  virtual ~DatabaseReacher() = default;
  // One target from the current pose (the engine homed the robot and placed the target): the
  // database's answer for the view, then while the end condition is not met and the database
  // answers the new view, further answers, at most `max_moves` (>= 1) database moves in all. The
  // result is judged by the learner's own end condition; pattern Hit, Neighbour or Miss (nothing
  // within the search window: no move). Checked like Learner::run(), and it has no samples: a
  // result with samples throws PluginFault. Throws what env throws.
  EpisodeResult reach(Environment& env, const Database& db, int max_moves);

 protected:
  virtual EpisodeResult do_reach(Environment& env, const Database& db, int max_moves) = 0;
};

// An optimiser stepped one control cycle at a time (a capability, above). The tracking loop calls
// start() at a view the database has no answer for, then step() every cycle while busy(), and
// streams each goal it returns to the robot (Robot::set_goal, mm, base frame). One per tracking
// loop, from the loop's thread only.
class StreamingOptimiser {
 public:
  virtual ~StreamingOptimiser() = default;
  // An iteration is under way: the loop does not consult the database.
  bool busy() const { return do_busy(); }
  // A miss with the tip at tip_mm and J (px, finite) there, at robot time now_s (s): starts an
  // iteration and returns the first goal. A goal that is not finite throws PluginFault.
  Vec3 start(const Vec3& tip_mm, double J, double now_s);
  // Each cycle while busy(): J is NaN where the view is incomplete. Returns the goal to stream
  // now, or nothing to keep the current one; a goal that is not finite throws PluginFault.
  std::optional<Vec3> step(const Vec3& tip_mm, double J, double now_s);

 protected:
  virtual bool do_busy() const = 0;
  virtual Vec3 do_start(const Vec3& tip_mm, double J, double now_s) = 0;
  virtual std::optional<Vec3> do_step(const Vec3& tip_mm, double J, double now_s) = 0;
};

class Learner {
 public:
  virtual ~Learner() = default;
  // Its DatabaseReacher, or nullptr when it has none. Lives as long as the learner.
  DatabaseReacher* database_reacher() { return do_database_reacher(); }
  // A new StreamingOptimiser seeded with `seed`, which waits at most settle_s (s, robot time) for
  // the arm to reach a goal before it takes J there; nullptr when the learner has none.
  std::unique_ptr<StreamingOptimiser> streaming_optimiser(std::uint64_t seed,
                                                          double settle_s) const {
    return do_streaming_optimiser(seed, settle_s);
  }
  // Runs one episode from the current pose: the backend's do_run(), its result checked (above).
  // Throws what env throws (EpisodeStopped; PluginFault or BackendError of the robot or the
  // vision), which the engine turns into a failed result, and PluginFault for a result that
  // breaks the contract.
  EpisodeResult run(Environment& env, const Database& db, Rng& rng);

 protected:
  // What each learner implements, called only through run(). Throws nothing of its own: let
  // what env throws pass.
  virtual EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) = 0;
  // The capabilities a learner has: override to hand them out (default: none).
  virtual DatabaseReacher* do_database_reacher() { return nullptr; }
  virtual std::unique_ptr<StreamingOptimiser> do_streaming_optimiser(std::uint64_t /*seed*/,
                                                                     double /*settle_s*/) const {
    return nullptr;
  }
};

}  // namespace calfree
