#include <calfree/learning/strategy.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace calfree {

namespace {

// (snprintf, not "(" + std::to_string(...) + ...: GCC 12's -Wrestrict misfires on that inside
// std::string at -O3, which made Release builds fail under -Werror)
std::string key_text(const Key& k) {
  char text[64];
  std::snprintf(text, sizeof text, "(%d, %d, %d, %d)", k.ax, k.ay, k.bx, k.by);
  return text;
}

// The samples a converged episode yields: the start (always), and with learn_visited every
// other position seen completely since trace index `first`, once per position.
std::vector<Sample> collect_samples(const Environment& env, std::size_t first, const View& start,
                                    const Vec3& start_tip, const Vec3& goal_tip, double final_J,
                                    bool learn_visited) {
  std::vector<Sample> out;
  out.push_back(Sample{start.key, goal_tip - start_tip, final_J, start.obs.offsets_px(), true});
  if (!learn_visited) return out;
  std::vector<Vec3> used{start_tip};
  const auto& trace = env.trace();
  for (std::size_t i = first; i < trace.size(); ++i) {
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

}  // namespace

LearnerOptions default_learner_options() {
  LearnerOptions o;  // stop_J: kDefaultStopJPx
  o.stop_ball = kDefaultStopBall;
  o.db_corrections = 3;
  o.search_window = 2;
  o.learn_visited = true;
  o.learn_hits = false;
  o.spsa.c_mm = 7;
  o.spsa.alpha = 200;
  o.spsa.max_iterations = 100;
  o.spsa.decay = false;
  o.spsa.decay_A = 10;
  o.spsa.max_step_mm = 30;
  o.spsa.on_lost = SpsaOptions::OnLost::Return;
  o.spsa.max_lost = 40;
  o.spsa.stop_J_px = o.stop_J_px;
  o.spsa.stop_ball = o.stop_ball;
  return o;
}

Schema learner_schema(Strategy strategy) {
  const LearnerOptions d = default_learner_options();
  Schema s;
  s.push_back(param::number("stop_J", d.stop_J_px, "px",
                            "fixed end condition: the episode succeeded when J = d1 + d2 < stop_J "
                            "(the paper's; used where stop_ball is 0 or the vision backend "
                            "reports no ball radius); in units of J_unit_px when that is not 1",
                            0, 1e6));
  s.push_back(param::number("J_unit_px", 1, "px",
                            "the unit of J in stop_J and spsa.alpha: one J unit is this many px "
                            "(1: J in px). The paper's J < 500 is in its image processor's units; "
                            "configs/paper.yaml derives its value in docs/paper.md",
                            1e-6, 1e6));
  s.push_back(param::number("stop_ball", d.stop_ball, "",
                            "end condition relative to the ball: J < stop_ball (r_A + r_B), r the "
                            "target ball's image radius in camera A and B (px, from the "
                            "detections: image data only), so it follows the ball's depth; 0: the "
                            "fixed stop_J",
                            0, 1000));
  const bool answers = strategy == Strategy::NeighbourSpsa || strategy == Strategy::DatabaseOnly;
  const bool spsa = strategy == Strategy::Spsa || strategy == Strategy::NeighbourSpsa;
  const bool broyden = strategy == Strategy::Broyden || strategy == Strategy::NeighbourSpsa;
  if (strategy != Strategy::Spsa)
    s.push_back(param::integer("search_window", d.search_window, "cells",
                               "search area around the key: every index within this many cells "
                               "(the paper's Fig. 8); 0 = exact hits only (broyden: where "
                               "broyden.init = database looks for the affine model)",
                               0, 50));
  if (answers) {
    s.push_back(param::integer("db_corrections", d.db_corrections, "",
                               "closed-loop database reaching: after a database move, while the "
                               "end condition is not met and the database answers the new view, "
                               "at most this many further database moves from where the tip is "
                               "(then SPSA, for the learning strategies); 0: the paper's one move",
                               0, 1000));
  }
  if (strategy == Strategy::DatabaseOnly) return s;
  s.push_back(param::integer("max_iterations", d.spsa.max_iterations, "",
                             "optimiser budget of an episode: SPSA iterations (each: perturbation "
                             "+ update), Broyden moves (probes, steps, returns)",
                             1, 1e6));
  s.push_back(param::flag("learn_visited", d.learn_visited,
                          "every position visited on the way to a converged goal also yields a "
                          "sample for its own key (beyond the paper; false: the paper's one "
                          "sample per episode)"));
  if (strategy == Strategy::NeighbourSpsa) {
    s.push_back(param::flag("learn_hits", d.learn_hits,
                            "also store a sample when a database hit reached the target without "
                            "refinement (the paper leaves the database unchanged then)"));
    s.push_back(param::text("optimiser", "spsa",
                            "the distance optimiser where the database did not reach: spsa (the "
                            "paper) or broyden (uncalibrated visual servoing)",
                            {"spsa", "broyden"}));
  }
  s.push_back(param::number("length_unit_mm", 1, "mm",
                            "the unit of length in spsa.c_mm, spsa.alpha and spsa.max_step_mm: one "
                            "unit is this many mm (1: mm). The paper's c = 30 is in its arm's "
                            "units; configs/paper.yaml derives its value in docs/paper.md",
                            1e-6, 1e6));
  if (broyden) {
    s.push_back(param::text("broyden.init", d.broyden_seeded ? "database" : "probe",
                            "where the Jacobian starts: probe (three exploratory moves) or "
                            "database (the affine model of the start view's cell; probes where "
                            "there is none)",
                            {"probe", "database"}));
    s.push_back(param::number("broyden.probe_mm", d.broyden.probe_mm, "mm",
                              "length of each exploratory move", 0.1, 1000));
    s.push_back(param::number("broyden.trust_mm", d.broyden.trust_mm, "mm",
                              "largest step (the trust radius halves on a step that makes J "
                              "worse or loses the target, and grows back to this)",
                              0.1, 10000));
    s.push_back(param::number("broyden.damping", d.broyden.damping, "",
                              "Levenberg-Marquardt damping lambda over the mean diagonal of "
                              "A^T A",
                              0, 100));
    s.push_back(param::integer("broyden.max_lost", d.broyden.max_lost, "",
                               "steps that lose the target per episode before it gives up", 0,
                               1e6));
  }
  if (!spsa) return s;
  s.push_back(param::number("spsa.c_mm", d.spsa.c_mm, "mm",
                            "perturbation c of eq. (3)-(4) (the paper: c = 30); in units of "
                            "length_unit_mm when that is not 1",
                            1e-3, 1e4));
  s.push_back(param::number("spsa.alpha", d.spsa.alpha, "mm^2/px",
                            "gain alpha of eq. (3)-(4) (the paper: alpha = 2.0); in length "
                            "units^2 per J unit when length_unit_mm or J_unit_px is not 1",
                            1e-6, 1e6));
  s.push_back(param::flag("spsa.decay", d.spsa.decay,
                          "Spall's decaying gains alpha_k = alpha/(k+1+A)^0.602, "
                          "c_k = c/(k+1)^0.101 (off: the paper's constant gains)"));
  s.push_back(param::number("spsa.decay_A", d.spsa.decay_A, "",
                            "Spall's stability constant A (with spsa.decay)", 0, 1e6));
  s.push_back(param::number("spsa.max_step_mm", d.spsa.max_step_mm, "mm",
                            "largest update |dw_t| of one iteration; 0 = no limit; in units of "
                            "length_unit_mm when that is not 1",
                            0, 1e5));
  s.push_back(param::text("spsa.on_lost", "return",
                          "target lost from a camera during a step: return to the last position "
                          "where both cameras saw it and draw a new perturbation, or stop",
                          {"return", "stop"}));
  s.push_back(param::integer("spsa.max_lost", d.spsa.max_lost, "",
                             "returns after a lost target per episode before it gives up", 0, 1e6));
  return s;
}

LearnerOptions learner_options(const Params& p, Strategy strategy) {
  LearnerOptions o = default_learner_options();
  // the keys' units (J_unit_px, length_unit_mm) to the px and mm the learners work in
  const double J_px = p.number("J_unit_px");
  o.stop_J_px = p.number("stop_J") * J_px;
  o.stop_ball = p.number("stop_ball");
  o.spsa.stop_J_px = o.stop_J_px;
  o.spsa.stop_ball = o.stop_ball;
  if (strategy != Strategy::Spsa) o.search_window = static_cast<int>(p.integer("search_window"));
  if (strategy == Strategy::NeighbourSpsa || strategy == Strategy::DatabaseOnly)
    o.db_corrections = static_cast<int>(p.integer("db_corrections"));
  if (strategy == Strategy::DatabaseOnly) return o;
  o.spsa.max_iterations = static_cast<int>(p.integer("max_iterations"));
  o.learn_visited = p.flag("learn_visited");
  if (strategy == Strategy::NeighbourSpsa) o.learn_hits = p.flag("learn_hits");
  const double L = p.number("length_unit_mm");
  if (strategy == Strategy::Broyden || strategy == Strategy::NeighbourSpsa) {
    o.broyden.stop_J_px = o.stop_J_px;
    o.broyden.stop_ball = o.stop_ball;
    o.broyden.max_iterations = o.spsa.max_iterations;
    o.broyden.probe_mm = p.number("broyden.probe_mm") * L;
    o.broyden.trust_mm = p.number("broyden.trust_mm") * L;
    o.broyden.damping = p.number("broyden.damping");
    o.broyden.max_lost = static_cast<int>(p.integer("broyden.max_lost"));
    o.broyden_seeded = p.text("broyden.init") == "database";
  }
  if (strategy == Strategy::Broyden) {
    o.optimiser = LearnerOptions::Optimiser::Broyden;
    return o;
  }
  if (strategy == Strategy::NeighbourSpsa && p.text("optimiser") == "broyden")
    o.optimiser = LearnerOptions::Optimiser::Broyden;
  // dw [mm] = -alpha L^2 / J_px * (dJ [px]) / (c [mm]) s, L = length_unit_mm
  o.spsa.c_mm = p.number("spsa.c_mm") * L;
  o.spsa.alpha = p.number("spsa.alpha") * L * L / J_px;
  o.spsa.decay = p.flag("spsa.decay");
  o.spsa.decay_A = p.number("spsa.decay_A");
  o.spsa.max_step_mm = p.number("spsa.max_step_mm") * L;
  o.spsa.on_lost =
      p.text("spsa.on_lost") == "stop" ? SpsaOptions::OnLost::Stop : SpsaOptions::OnLost::Return;
  o.spsa.max_lost = static_cast<int>(p.integer("spsa.max_lost"));
  return o;
}

EpisodeResult run_episode(Strategy strategy, const LearnerOptions& o, Environment& env,
                          const Database& db, Rng& rng) {
  EpisodeResult res;
  const int moves0 = env.moves(), observations0 = env.observations();
  const std::size_t first = env.trace().size();
  auto finish = [&](EpisodeResult& r, const Vec3& start_tip) {
    r.moves = env.moves() - moves0;
    r.observations = env.observations() - observations0;
    r.deviation_mm = env.tip_mm() - start_tip;
    r.final_J = env.last().complete ? env.last().J : std::numeric_limits<double>::quiet_NaN();
    r.tip_error_mm = env.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
  };
  auto reached = [&](const View& v) {
    return v.complete && v.J < stop_threshold(v, o.stop_J_px, o.stop_ball);
  };

  const Vec3 start_tip = env.tip_mm();
  const View start = env.observe("start");
  res.pattern = strategy == Strategy::DatabaseOnly ? Pattern::Miss : Pattern::Cold;
  if (!start.complete) {
    res.message = "not seen at the start: " + missing_markers(start);
    finish(res, start_tip);
    return res;
  }

  // the database's answer for the start view (spsa never asks)
  std::optional<Answer> answer;
  if (strategy == Strategy::NeighbourSpsa || strategy == Strategy::DatabaseOnly)
    answer = db.answer(start.key, start.obs.offsets_px(), o.search_window);
  if (strategy == Strategy::DatabaseOnly && !answer) {
    res.message = "no datum for key " + key_text(start.key) + " within " +
                  std::to_string(o.search_window) + " cells";
    finish(res, start_tip);
    return res;
  }

  // closed-loop database reaching: the answer for the start view, then while the end condition
  // is not met and the database answers the view the tip has now, its answer from there
  int corrections = 0;
  if (answer) {
    res.pattern = answer->distance == 0 ? Pattern::Hit : Pattern::Neighbour;
    Vec3 good_tip = start_tip;  // the last position where both cameras saw the target
    double good_J = start.J;    // J there
    for (int step = 0;; ++step) {
      const MoveResult m = env.move_by(answer->deviation_mm);
      ++res.db_moves;
      const bool limited = m.status != MoveStatus::Reached;
      if (limited) ++res.db_moves_limited;
      const View& v = env.observe(step > 0                  ? "correction"
                                  : answer->distance == 0.0 ? "database"
                                                            : "neighbour");
      if (step == 0) {
        res.first_move.made = true;
        res.first_move.success = reached(v);
        res.first_move.limited = limited;
        if (v.complete) res.first_move.J = v.J;
        res.first_move.tip_error_mm =
            env.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
      }
      if (!v.complete && strategy == Strategy::DatabaseOnly && step == 0) {
        res.message = "not seen after the move: " + missing_markers(v);
        finish(res, start_tip);
        return res;
      }
      if (!v.complete || (step > 0 && v.J >= good_J)) {
        // the answer led out of view, or a correction made J worse: back to where both cameras
        // saw the target, and no more database moves
        env.move_by(good_tip - env.tip_mm());
        const View& back = env.observe("return");
        if (!back.complete) {
          res.message = "not seen after returning: " + missing_markers(back);
          finish(res, start_tip);
          return res;
        }
        break;
      }
      good_tip = env.tip_mm();
      good_J = v.J;
      if (reached(v) || step >= o.db_corrections) break;
      answer = db.answer(v.key, v.obs.offsets_px(), o.search_window);
      if (!answer) break;
      ++corrections;
    }
  }

  if (strategy == Strategy::DatabaseOnly) {
    const View& v = env.last();
    res.success = reached(v);
    if (!res.success)
      res.message = "J = " + std::to_string(v.J) + " px after " + std::to_string(res.db_moves) +
                    " database move" + (res.db_moves == 1 ? "" : "s");
    finish(res, start_tip);
    return res;
  }

  // a hit that reached the goal with its single move teaches nothing new (the paper); every other
  // episode refines by SPSA where the database moves did not reach, and stores what it found
  const bool single_hit = res.pattern == Pattern::Hit && corrections == 0 && reached(env.last());
  if (reached(env.last())) {
    res.success = true;
  } else {
    if (o.optimiser == LearnerOptions::Optimiser::Broyden) {
      BroydenOptions bo = o.broyden;
      bo.stop_J_px = o.stop_J_px;
      bo.stop_ball = o.stop_ball;
      const auto seed =
          o.broyden_seeded ? jacobian_from_database(db, env.last(), o.search_window) : std::nullopt;
      const BroydenResult br = run_broyden(env, bo, seed);
      res.success = br.converged;
      res.message = br.message;
    } else {
      SpsaOptions so = o.spsa;
      so.stop_J_px = o.stop_J_px;
      so.stop_ball = o.stop_ball;
      const SpsaResult sr = run_spsa(env, rng, so);
      res.success = sr.converged;
      res.message = sr.message;
    }
  }
  finish(res, start_tip);
  if (res.success && (!single_hit || o.learn_hits))
    res.samples =
        collect_samples(env, first, start, start_tip, env.tip_mm(), res.final_J, o.learn_visited);
  return res;
}

}  // namespace calfree
