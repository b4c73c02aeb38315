// The parts the learner plugins are made of (paper section IV-B, Fig. 7): the keys they share, each
// defined once (EndCondition, DatabaseMoves, Refinement; SpsaKeys in spsa.hpp, BroydenKeys in
// broyden.hpp), and the steps of an episode (EpisodeScope, reach_from_database,
// database_moves, collect_samples). Each learner folder composes them:
//
// - spsa:           SPSA from the start position (pattern cold); stores the converged deviation.
// - neighbour_spsa: the database answers the start view (Database::answer: the key's cell, or
//                   the nearest in the search area, every key index within search_window
//                   cells) -> move by the answer (pattern hit, or neighbour for a nearby cell).
//                   While the end condition is not met and the database answers the new view,
//                   up to db_corrections further database moves from where the tip is (closed-
//                   loop reaching); then SPSA where still needed. Nothing near: SPSA from the
//                   start (pattern cold). After a converged episode the deviation from the
//                   start to the goal is stored under the start key. A hit whose single move
//                   reached the target leaves the database as it is (the paper: "Then the
//                   database does not modified") unless learn_hits.
// - database_only:  the same database moves (the first and up to db_corrections more), then
//                   stop; no exploration, no learning. Nothing found: pattern miss, no move.
//                   The real-time mode.
// - broyden:        uncalibrated visual servoing (broyden.hpp) from the start position every
//                   episode (pattern cold), its Jacobian from three probes or, with
//                   broyden.init = database, from the database's affine model at the start
//                   view; stores what it found like spsa. A peer for `calfree compare`.
// neighbour_spsa with `optimiser: broyden` refines with Broyden's method instead of SPSA.
//
// End condition: J < stop_ball (r_A + r_B), the target ball's image radii (stop_threshold());
// with stop_ball = 0 (the paper's settings) or no radius from the vision backend, J < stop_J.
//
// learn_visited (spsa, neighbour_spsa; beyond the paper; on by default): every position visited on
// the way to a converged goal where both cameras saw the target also yields a sample for its own
// key: the deviation from that position to the goal. Measured on the mock rig (bench/learning,
// `learning_figures patterns`): a block of 100 episodes is half hits after 200 episodes instead
// of 500-600, and the mean moves per episode over 1000 episodes drop from about 39 to 30.
//
// Tuned defaults (the member initializers of the key structs; learner test rig, mock robot,
// projected vision with occlusion, 200 seeded targets, `learning_figures cold`): stop_J = 50 px,
// spsa.c_mm = 7, spsa.alpha = 200 mm^2/px, spsa.max_step_mm = 30, constant gains, max_iterations =
// 100, spsa.max_lost = 40: every target both cameras see at the start is reached (97 % of the 200;
// the other 3 % start out of view), median 84 moves, the marker 36 mm from the ball's centre
// (ball 20 mm + marker 10 mm: touching). stop_J cannot be much lower: the marker inside or
// behind the ball is hidden, so J below about 20-40 px is never observed on this rig. The
// paper's gains read in mm and px (c = 30 mm, alpha = 2 mm^2/px) move about 1 mm per iteration
// here and reach no target within 100 iterations; configs/paper.yaml reads them in the paper's
// units on a rig at the paper's scale instead (docs/paper.md).
//
// Learners return samples; they never write the database. Every move and observation goes
// through the Environment.
#pragma once

#include <calfree/database.hpp>
#include <calfree/environment.hpp>
#include <calfree/learner.hpp>
#include <calfree/learning/broyden.hpp>
#include <calfree/learning/spsa.hpp>
#include <calfree/params.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace calfree {

// The default end condition relative to the ball (learner.stop_ball): J < r_A + r_B. At the goal
// the ball is about 21 px in radius in each default camera and the floor of J (the marker
// against the ball) 0.5 to 0.8 of r_A + r_B (scripts/answers.sh, docs/answers.md).
inline constexpr double kDefaultStopBall = 1.0;

// Keys stop_J, J_unit_px, stop_ball: when an episode has reached its target (every learner).
struct EndCondition {
  double stop_J = kDefaultStopJPx;  // in J units
  double J_unit_px = 1;
  double stop_ball = kDefaultStopBall;
  static Fields<EndCondition> fields();
  double stop_J_px() const { return stop_J * J_unit_px; }
  // The view meets the end condition (stop_threshold(), environment.hpp).
  bool met(const View& view) const {
    return view.complete && view.J < stop_threshold(view, stop_J_px(), stop_ball);
  }
};

// Keys search_window, db_corrections: the database's moves (neighbour_spsa, database_only; the
// broyden learner's init: database reads search_window only).
struct DatabaseMoves {
  int search_window = 2;
  int db_corrections = 3;
  static Fields<DatabaseMoves> fields();
  // The same with at most `max_moves` database moves in all (DatabaseReacher::reach).
  DatabaseMoves at_most(int max_moves) const {
    DatabaseMoves m = *this;
    m.db_corrections = max_moves - 1;
    return m;
  }
};

// Keys max_iterations, learn_visited, length_unit_mm: the optimiser's budget and what a converged
// episode stores (spsa, neighbour_spsa, broyden).
struct Refinement {
  int max_iterations = 100;
  bool learn_visited = true;
  double length_unit_mm = 1;
  static Fields<Refinement> fields();
};

// The optimisers' options in mm and px, from keys in the learner's units:
// dw [mm] = -alpha L^2 / J_px * (dJ [px]) / (c [mm]) s, L = length_unit_mm.
SpsaOptions spsa_options(const SpsaKeys& keys, const EndCondition& end, const Refinement& refine);
BroydenOptions broyden_options(const BroydenKeys& keys, const EndCondition& end,
                               const Refinement& refine);

// An episode under way: where it started, so that finish() can fill in what every result
// reports (moves, observations, deviation, final J, tip error).
class EpisodeScope {
 public:
  explicit EpisodeScope(Environment& env);
  const Vec3& start_tip() const { return start_tip_; }
  std::size_t first_trace() const { return first_trace_; }
  // Fills moves, observations, deviation_mm, final_J and tip_error_mm of `result`; returns it.
  EpisodeResult& finish(EpisodeResult& result) const;

 private:
  Environment& env_;
  int moves0_, observations0_;
  std::size_t first_trace_;
  Vec3 start_tip_;
};

// The episode's start view, or nullopt when it is incomplete: then result.message says what the
// cameras miss ("not seen at the start: ...") and the episode is over.
std::optional<View> observe_start(Environment& env, EpisodeResult& result);

// A cold episode (spsa, broyden): the start view, then `refine(result)` unless it already meets
// the end condition; a converged episode yields collect_samples(). Pattern Cold.
template <typename Refine>
EpisodeResult cold_episode(Environment& env, const EndCondition& end, bool learn_visited,
                           Refine&& refine);

// Closed-loop database reaching from `start` with the database's `answer` for it (the paper's
// hit or neighbour move, then up to moves.db_corrections corrections while the end condition is
// not met and the database answers the tip's new view). Counts the database moves and the first
// move's figures into `result` and sets its pattern (Hit or Neighbour). A move that leads out of
// view or a correction that makes J worse goes back to where both cameras last saw the target
// and ends the database moves; with `stop_if_first_lost` (the real-time mode) a first move out
// of view ends the episode there instead (returns false, result.message says why). Returns
// false when the episode cannot go on (out of view, even after returning).
struct DatabaseReach {
  bool ok = true;       // false: the episode ended (result.message says why)
  int corrections = 0;  // database moves after the first
};
DatabaseReach database_moves(Environment& env, const Database& db, const View& start, Answer answer,
                             const DatabaseMoves& moves, const EndCondition& end,
                             bool stop_if_first_lost, EpisodeResult& result);

// The real-time mode, a whole episode: observe, the database's answer within the search window,
// its moves (database_moves with stop_if_first_lost), the result judged by `end`; nothing
// found is pattern Miss and no move. Never learns (no samples).
EpisodeResult reach_from_database(Environment& env, const Database& db, const DatabaseMoves& moves,
                                  const EndCondition& end);

// Refining where the database did not reach, from the current (complete) view: SPSA (the paper)
// or Broyden's method, its Jacobian from the database's model at the view when `seed_from` is set
// (within that many cells), else from probes. Sets result.success and result.message.
void refine_by_spsa(Environment& env, Rng& rng, const SpsaOptions& options, EpisodeResult& result);
void refine_by_broyden(Environment& env, const Database& db, const BroydenOptions& options,
                       std::optional<int> seed_from, EpisodeResult& result);

// The samples a converged episode yields: the start view (always), and with learn_visited every
// other position seen completely since the scope's start, once per position; each the deviation
// from there to the tip's position now.
std::vector<Sample> collect_samples(Environment& env, const EpisodeScope& scope, const View& start,
                                    double final_J, bool learn_visited);

template <typename Refine>
EpisodeResult cold_episode(Environment& env, const EndCondition& end, bool learn_visited,
                           Refine&& refine) {
  const EpisodeScope scope(env);
  EpisodeResult res;
  res.pattern = Pattern::Cold;
  const std::optional<View> start = observe_start(env, res);
  if (!start) return scope.finish(res);
  if (end.met(*start))
    res.success = true;
  else
    refine(res);
  scope.finish(res);
  if (res.success) res.samples = collect_samples(env, scope, *start, res.final_J, learn_visited);
  return res;
}

}  // namespace calfree
