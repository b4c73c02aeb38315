// example_greedy: the template for learner plugins. The database's answer for the start view when
// it has one, then a greedy search on J (a step along each axis in turn, kept when J falls,
// halved when no axis helps) until the end condition holds; a converged episode teaches the
// database the move from the start to where it ended. It also reaches from the database alone
// (the DatabaseReacher capability), so `calfree eval` can rate a database with it. Copy this
// folder, rename the class and the plugin name, and replace the search with yours.
//
// Config keys (`learner: {plugin: example_greedy, ...}`): the members of GreedyParameters below.
#include <calfree/plugin.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

namespace example {

// One member per config key, its initializer the default, one fields() line per key (params.hpp).
struct GreedyParameters {
  double stop_J = 50;
  double stop_ball = 1;
  int search_window = 2;
  double step_mm = 40;
  double min_step_mm = 2;
  int max_moves = 300;

  static calfree::Fields<GreedyParameters> fields() {
    using P = GreedyParameters;
    using namespace calfree::param;
    return {
        // stop_J, stop_ball: the names the engine reports an end condition by (learner.hpp)
        field("stop_J", &P::stop_J, "px", "fixed end condition J < stop_J (where stop_ball is 0)",
              0, 1e6),
        field("stop_ball", &P::stop_ball, "",
              "end condition J < stop_ball (r_A + r_B), r the ball's image radii; 0: stop_J", 0,
              100),
        field("search_window", &P::search_window, "cells",
              "the database's search area around the start key (0: exact hits only)", 0, 50),
        field("step_mm", &P::step_mm, "mm", "first step of the greedy search", 0.1, 500),
        field("min_step_mm", &P::min_step_mm, "mm", "the search gives up below this step", 0.01,
              100),
        field("max_moves", &P::max_moves, "", "moves per episode, database move included", 1,
              10000),
    };
  }
};

class GreedyLearner final : public calfree::Learner, public calfree::DatabaseReacher {
 public:
  using Parameters = GreedyParameters;  // the registration macro derives the schema from it

  // Checks across keys: `calfree check` runs it without making the learner.
  static void validate(const calfree::Params& p) {
    const auto c = calfree::load<Parameters>(p);
    if (c.min_step_mm >= c.step_mm) p.fail("min_step_mm", "must be below step_mm");
  }

  explicit GreedyLearner(const calfree::Params& p) : cfg_(calfree::load<Parameters>(p)) {}

 protected:
  // One episode from the current pose (the engine homed the robot and placed the target).
  calfree::EpisodeResult do_run(calfree::Environment& env, const calfree::Database& db,
                                calfree::Rng&) override {
    Episode e(env, cfg_);
    if (!e.start()) return e.finish();
    e.database_move(db, cfg_.search_window);
    search(e);
    calfree::EpisodeResult& r = e.finish();
    // what the database should learn (the engine merges it): the move from the start view to
    // the converged position, under the start view's key
    if (r.success)
      r.samples.push_back(calfree::Sample{e.start_view.key, r.deviation_mm, r.final_J,
                                          e.start_view.obs.offsets_px(), true});
    return r;
  }

  // The capability: up to max_moves database answers from where the tip is, no search, no
  // samples.
  calfree::EpisodeResult do_reach(calfree::Environment& env, const calfree::Database& db,
                                  int max_moves) override {
    Episode e(env, cfg_);
    if (!e.start()) return e.finish();
    for (int k = 0; k < max_moves && !e.done() && e.database_move(db, cfg_.search_window); ++k) {
    }
    return e.finish();
  }
  calfree::DatabaseReacher* do_database_reacher() override { return this; }

 private:
  // What one episode keeps: where it started, the counts, the result it fills.
  struct Episode {
    Episode(calfree::Environment& env, const GreedyParameters& cfg)
        : env(env),
          cfg(cfg),
          moves0(env.moves()),
          observations0(env.observations()),
          start_tip(env.tip_mm()) {
      result.pattern = calfree::Pattern::Cold;
    }
    // The start view; false (and why in the message) when a camera misses a marker.
    bool start() {
      start_view = env.observe("start");
      if (!start_view.complete) result.message = "not seen at the start";
      return start_view.complete;
    }
    bool done() const {
      const calfree::View& v = env.last();
      return v.complete && v.J < calfree::stop_threshold(v, cfg.stop_J, cfg.stop_ball);
    }
    // The database's answer for the view the tip has now, if any: one move (false: none).
    bool database_move(const calfree::Database& db, int window) {
      const calfree::View now = env.last();
      if (!now.complete) return false;
      const auto answer = db.answer(now.key, now.obs.offsets_px(), window);
      if (!answer) return false;
      const bool first = result.db_moves == 0;
      const calfree::MoveResult m = env.move_by(answer->deviation_mm);
      ++result.db_moves;
      if (m.status != calfree::MoveStatus::Reached) ++result.db_moves_limited;
      const calfree::View& v = env.observe("database");
      if (first) {
        result.pattern =
            answer->distance == 0 ? calfree::Pattern::Hit : calfree::Pattern::Neighbour;
        result.first_move.made = true;
        result.first_move.success = done();
        result.first_move.limited = m.status != calfree::MoveStatus::Reached;
        if (v.complete) result.first_move.J = v.J;
        result.first_move.tip_error_mm =
            env.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
      }
      return true;
    }
    // The result's figures, from the Environment's counts (they count the whole session).
    calfree::EpisodeResult& finish() {
      result.success = done();
      result.moves = env.moves() - moves0;
      result.observations = env.observations() - observations0;
      result.deviation_mm = env.tip_mm() - start_tip;
      result.final_J =
          env.last().complete ? env.last().J : std::numeric_limits<double>::quiet_NaN();
      result.tip_error_mm = env.true_error_mm().value_or(std::numeric_limits<double>::quiet_NaN());
      if (!result.success && result.message.empty()) result.message = "end condition not met";
      return result;
    }

    calfree::Environment& env;
    const GreedyParameters& cfg;
    int moves0, observations0;
    calfree::Vec3 start_tip;
    calfree::View start_view;
    calfree::EpisodeResult result;
  };

  // Greedy search from where the tip is: along x, y, z, both ways, keep what lowers J; halve
  // the step when nothing does. A view that loses a marker is undone.
  void search(Episode& e) const {
    double step = cfg_.step_mm;
    auto moves_left = [&] { return e.env.moves() - e.moves0 < cfg_.max_moves - 1; };
    if (!e.env.last().complete) {  // the database move lost the target: back to the start
      e.env.move_by(e.start_tip - e.env.tip_mm());
      e.env.observe("return");
    }
    while (!e.done() && step >= cfg_.min_step_mm && moves_left() && e.env.last().complete) {
      bool better = false;
      for (int axis = 0; axis < 3 && !e.done() && moves_left(); ++axis) {
        for (const double sign : {1.0, -1.0}) {
          const double J = e.env.last().J;
          calfree::Vec3 d = calfree::Vec3::Zero();
          d[axis] = sign * step;
          e.env.move_by(d);
          const calfree::View& v = e.env.observe("greedy");
          if (v.complete && v.J < J) {
            better = true;
            break;
          }
          e.env.move_by(-d);  // undo: J rose, or a marker left a camera
          e.env.observe("undo");
          if (!moves_left()) break;
        }
      }
      if (!better) step /= 2;
    }
  }

  GreedyParameters cfg_;
};

}  // namespace example

CALFREE_REGISTER_LEARNER(example::GreedyLearner, "example_greedy", "1.0.0",
                         "example out-of-tree learner: the database's answer, then a greedy "
                         "search on J; reaches from the database alone for eval")
