// The `broyden` learner plugin: Broyden uncalibrated visual servoing from the start position
// every episode (pattern cold), its Jacobian from three probes or, with broyden.init: database,
// from the database's affine model at the start view; stores what it found like spsa. A peer for
// `calfree compare`.
//
// Config keys, in this order: stop_J, J_unit_px, stop_ball (EndCondition); search_window (where
// broyden.init: database looks for the model); max_iterations, learn_visited, length_unit_mm
// (Refinement); broyden.* (BroydenKeys). Defaults, units, ranges and docs: learning/reaching.cpp
// and learning/broyden.cpp, or `calfree reference`.
#include <calfree/learning/reaching.hpp>
#include <calfree/plugin.hpp>

namespace calfree {
namespace {

struct BroydenParameters {
  EndCondition end;
  DatabaseMoves moves;  // search_window only
  Refinement refine;
  BroydenKeys broyden;
  static Fields<BroydenParameters> fields() {
    using P = BroydenParameters;
    using namespace param;
    Fields<DatabaseMoves> window = DatabaseMoves::fields();
    window.resize(1);  // search_window: the key of DatabaseMoves this learner reads
    return list<P>(group("", &P::end, EndCondition::fields()), group("", &P::moves, window),
                   group("", &P::refine, Refinement::fields()),
                   group("broyden.", &P::broyden, BroydenKeys::fields()));
  }
};

class BroydenLearner final : public Learner {
 public:
  using Parameters = BroydenParameters;
  explicit BroydenLearner(const Params& params) : p_(load<Parameters>(params)) {}

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng&) override {
    return cold_episode(env, p_.end, p_.refine.learn_visited, [&](EpisodeResult& res) {
      refine_by_broyden(env, db, broyden_options(p_.broyden, p_.end, p_.refine),
                        p_.broyden.init == BroydenKeys::Init::Database
                            ? std::optional<int>(p_.moves.search_window)
                            : std::nullopt,
                        res);
    });
  }

 private:
  Parameters p_;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_LEARNER(calfree::BroydenLearner, "broyden", "1.0.0",
                         "Broyden uncalibrated visual servoing (a 4 x 3 image Jacobian from "
                         "probes or the database, rank-one updates, damped Gauss-Newton steps)")
