#include <calfree/learning/reaching.hpp>

#include <cmath>
#include <limits>
#include <string>

namespace calfree {

Fields<EndCondition> EndCondition::fields() {
  using P = EndCondition;
  using namespace param;
  return {
      field("stop_J", &P::stop_J, "px",
            "fixed end condition: the episode succeeded when J = d1 + d2 < stop_J (the paper's; "
            "used where stop_ball is 0 or the vision backend reports no ball radius); in units of "
            "J_unit_px when that is not 1",
            0, 1e6),
      field("J_unit_px", &P::J_unit_px, "px",
            "the unit of J in stop_J and spsa.alpha: one J unit is this many px (1: J in px). The "
            "paper's J < 500 is in its image processor's units; configs/paper.yaml derives its "
            "value in docs/paper.md",
            1e-6, 1e6),
      field("stop_ball", &P::stop_ball, "",
            "end condition relative to the ball: J < stop_ball (r_A + r_B), r the target ball's "
            "image radius in camera A and B (px, from the detections: image data only), so it "
            "follows the ball's depth; 0: the fixed stop_J",
            0, 1000),
  };
}

Fields<DatabaseMoves> DatabaseMoves::fields() {
  using P = DatabaseMoves;
  using namespace param;
  return {
      field("search_window", &P::search_window, "cells",
            "search area around the key: every index within this many cells (the paper's Fig. "
            "8); 0 = exact hits only (broyden: where broyden.init = database looks for the "
            "affine model)",
            0, 50),
      field("db_corrections", &P::db_corrections, "",
            "closed-loop database reaching: after a database move, while the end condition is "
            "not met and the database answers the new view, at most this many further database "
            "moves from where the tip is (then SPSA, for the learning strategies); 0: the "
            "paper's one move",
            0, 1000),
  };
}

Fields<Refinement> Refinement::fields() {
  using P = Refinement;
  using namespace param;
  return {
      field("max_iterations", &P::max_iterations, "",
            "optimiser budget of an episode: SPSA iterations (each: perturbation + update), "
            "Broyden moves (probes, steps, returns)",
            1, 1e6),
      field("learn_visited", &P::learn_visited, "",
            "every position visited on the way to a converged goal also yields a sample for its "
            "own key (beyond the paper; false: the paper's one sample per episode)"),
      field("length_unit_mm", &P::length_unit_mm, "mm",
            "the unit of length in spsa.c_mm, spsa.alpha and spsa.max_step_mm: one unit is this "
            "many mm (1: mm). The paper's c = 30 is in its arm's units; configs/paper.yaml "
            "derives its value in docs/paper.md",
            1e-6, 1e6),
  };
}

SpsaOptions spsa_options(const SpsaKeys& k, const EndCondition& end, const Refinement& refine) {
  const double L = refine.length_unit_mm;
  SpsaOptions o;
  o.c_mm = k.c_mm * L;
  o.alpha = k.alpha * L * L / end.J_unit_px;
  o.stop_J_px = end.stop_J_px();
  o.stop_ball = end.stop_ball;
  o.max_iterations = refine.max_iterations;
  o.decay = k.decay;
  o.decay_A = k.decay_A;
  o.max_step_mm = k.max_step_mm * L;
  o.on_lost = k.on_lost;
  o.max_lost = k.max_lost;
  return o;
}

BroydenOptions broyden_options(const BroydenKeys& k, const EndCondition& end,
                               const Refinement& refine) {
  const double L = refine.length_unit_mm;
  BroydenOptions o;
  o.stop_J_px = end.stop_J_px();
  o.stop_ball = end.stop_ball;
  o.max_iterations = refine.max_iterations;
  o.probe_mm = k.probe_mm * L;
  o.trust_mm = k.trust_mm * L;
  o.damping = k.damping;
  o.max_lost = k.max_lost;
  return o;
}

EpisodeScope::EpisodeScope(Environment& env)
    : env_(env),
      moves0_(env.moves()),
      observations0_(env.observations()),
      first_trace_(env.trace().size()),
      start_tip_(env.tip_mm()) {}

EpisodeResult& EpisodeScope::finish(EpisodeResult& r) const {
  r.moves = env_.moves() - moves0_;
  r.observations = env_.observations() - observations0_;
  r.deviation_mm = env_.tip_mm() - start_tip_;
  r.final_J = env_.last().complete ? env_.last().J : std::numeric_limits<double>::quiet_NaN();
  r.tip_error_mm = env_.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
  return r;
}

std::optional<View> observe_start(Environment& env, EpisodeResult& res) {
  const View& start = env.observe("start");
  if (start.complete) return start;
  res.message = "not seen at the start: " + missing_markers(start);
  return std::nullopt;
}

DatabaseReach database_moves(Environment& env, const Database& db, const View& start, Answer answer,
                             const DatabaseMoves& moves, const EndCondition& end,
                             bool stop_if_first_lost, EpisodeResult& res) {
  DatabaseReach out;
  res.pattern = answer.distance == 0 ? Pattern::Hit : Pattern::Neighbour;
  Vec3 good_tip = env.tip_mm();  // the last position where both cameras saw the target
  double good_J = start.J;       // J there
  for (int step = 0;; ++step) {
    const MoveResult m = env.move_by(answer.deviation_mm);
    ++res.db_moves;
    const bool limited = m.status != MoveStatus::Reached;
    if (limited) ++res.db_moves_limited;
    const View& v = env.observe(step > 0                 ? "correction"
                                : answer.distance == 0.0 ? "database"
                                                         : "neighbour");
    if (step == 0) {
      res.first_move.made = true;
      res.first_move.success = end.met(v);
      res.first_move.limited = limited;
      if (v.complete) res.first_move.J = v.J;
      res.first_move.tip_error_mm =
          env.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
    }
    if (!v.complete && stop_if_first_lost && step == 0) {
      res.message = "not seen after the move: " + missing_markers(v);
      out.ok = false;
      return out;
    }
    if (!v.complete || (step > 0 && v.J >= good_J)) {
      // the answer led out of view, or a correction made J worse: back to where both cameras
      // saw the target, and no more database moves
      env.move_by(good_tip - env.tip_mm());
      const View& back = env.observe("return");
      if (!back.complete) {
        res.message = "not seen after returning: " + missing_markers(back);
        out.ok = false;
      }
      return out;
    }
    good_tip = env.tip_mm();
    good_J = v.J;
    if (end.met(v) || step >= moves.db_corrections) return out;
    const std::optional<Answer> next = db.answer(v.key, v.obs.offsets_px(), moves.search_window);
    if (!next) return out;
    answer = *next;
    ++out.corrections;
  }
}

EpisodeResult reach_from_database(Environment& env, const Database& db, const DatabaseMoves& moves,
                                  const EndCondition& end) {
  const EpisodeScope scope(env);
  EpisodeResult res;
  res.pattern = Pattern::Miss;
  const std::optional<View> start = observe_start(env, res);
  if (!start) return scope.finish(res);
  const std::optional<Answer> answer =
      db.answer(start->key, start->obs.offsets_px(), moves.search_window);
  if (!answer) {
    res.message = "no datum for key " + key_text(start->key) + " within " +
                  std::to_string(moves.search_window) + " cells";
    return scope.finish(res);
  }
  if (!database_moves(env, db, *start, *answer, moves, end, true, res).ok) return scope.finish(res);
  const View& v = env.last();
  res.success = end.met(v);
  if (!res.success)
    res.message = "J = " + std::to_string(v.J) + " px after " + std::to_string(res.db_moves) +
                  " database move" + (res.db_moves == 1 ? "" : "s");
  return scope.finish(res);
}

void refine_by_spsa(Environment& env, Rng& rng, const SpsaOptions& options, EpisodeResult& res) {
  const SpsaResult r = run_spsa(env, rng, options);
  res.success = r.converged;
  res.message = r.message;
}

void refine_by_broyden(Environment& env, const Database& db, const BroydenOptions& options,
                       std::optional<int> seed_from, EpisodeResult& res) {
  const auto seed = seed_from ? jacobian_from_database(db, env.last(), *seed_from) : std::nullopt;
  const BroydenResult r = run_broyden(env, options, seed);
  res.success = r.converged;
  res.message = r.message;
}

std::vector<Sample> collect_samples(Environment& env, const EpisodeScope& scope, const View& start,
                                    double final_J, bool learn_visited) {
  const Vec3 goal_tip = env.tip_mm();
  std::vector<Sample> out;
  out.push_back(
      Sample{start.key, goal_tip - scope.start_tip(), final_J, start.obs.offsets_px(), true});
  if (!learn_visited) return out;
  std::vector<Vec3> used{scope.start_tip()};
  const auto& trace = env.trace();
  for (std::size_t i = scope.first_trace(); i < trace.size(); ++i) {
    const TraceStep& t = trace[i];
    if (!t.complete) continue;
    bool seen = false;
    for (const Vec3& p : used) seen = seen || (p - t.tip_mm).norm() < 1e-6;
    if (seen) continue;
    used.push_back(t.tip_mm);
    out.push_back(Sample{t.key, goal_tip - t.tip_mm, final_J, t.offsets_px, true});
  }
  return out;
}

}  // namespace calfree
