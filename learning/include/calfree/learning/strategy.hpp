// The episode logic of the three learner plugins (paper section IV-B, Fig. 7):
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
// Tuned defaults (default_learner_options(); learner test rig, mock robot, projected vision with
// occlusion, 200 seeded targets, `learning_figures cold`): stop_J = 50 px, spsa.c_mm = 7,
// spsa.alpha = 200 mm^2/px, spsa.max_step_mm = 30, constant gains, max_iterations = 100,
// spsa.max_lost = 40: every target both cameras see at the start is reached (97 % of the 200;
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

namespace calfree {

enum class Strategy { Spsa, NeighbourSpsa, DatabaseOnly, Broyden };

// The default end condition relative to the ball (learner.stop_ball): J < r_A + r_B. At the goal
// the ball is about 19 px in radius in each default camera and the floor of J (the marker
// against the ball) 0.5 to 0.8 of r_A + r_B (scripts/answers.sh, docs/answers.md).
inline constexpr double kDefaultStopBall = 1.0;

struct LearnerOptions {
  double stop_J_px = kDefaultStopJPx;  // the episode succeeded when J < stop_J, px
  double stop_ball = 0;    // > 0: ... when J < stop_ball (r_A + r_B) instead (stop_threshold())
  int db_corrections = 0;  // database moves after the first while J misses the end condition
  int search_window = 2;   // search area: key indices within this many cells; 0 = exact only
  bool learn_visited = true;
  bool learn_hits = false;
  SpsaOptions spsa;  // spsa.stop_J_px is stop_J_px
  // the distance optimiser where the database did not reach: SPSA (the paper) or Broyden
  enum class Optimiser { Spsa, Broyden } optimiser = Optimiser::Spsa;
  BroydenOptions broyden;       // broyden.stop_J_px is stop_J_px
  bool broyden_seeded = false;  // broyden.init = database
};

// Tuned defaults for the simulated arms (see docs in the schema): used by the schemas below.
LearnerOptions default_learner_options();

// The config keys of `learner: {plugin: <strategy>, ...}` for one strategy:
//   stop_J (px), J_unit_px, stop_ball; search_window (cells; not spsa), db_corrections
//   (neighbour_spsa, database_only); max_iterations, learn_visited, length_unit_mm (not
//   database_only); learn_hits, optimiser (neighbour_spsa); spsa.c_mm, spsa.alpha, spsa.decay,
//   spsa.decay_A, spsa.max_step_mm, spsa.on_lost, spsa.max_lost (spsa, neighbour_spsa);
//   broyden.init, broyden.probe_mm, broyden.trust_mm, broyden.damping, broyden.max_lost
//   (broyden, neighbour_spsa).
Schema learner_schema(Strategy strategy);
// Reads the keys of learner_schema(strategy) from validated params.
LearnerOptions learner_options(const Params& params, Strategy strategy);

// Runs one episode from the current pose. Throws only EpisodeStopped (from env).
EpisodeResult run_episode(Strategy strategy, const LearnerOptions& options, Environment& env,
                          const Database& db, Rng& rng);

}  // namespace calfree
