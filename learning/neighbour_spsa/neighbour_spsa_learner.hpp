// neighbour_spsa: the paper's three movement patterns. The database answers the start view (the
// key's cell, or the nearest in the search area) -> move by the answer (pattern hit, or neighbour
// for a nearby cell), then up to db_corrections further database moves while the end condition
// is not met; then SPSA (or Broyden, optimiser: broyden) where still needed. Nothing near: SPSA
// from the start (pattern cold). A converged episode stores the deviation from the start to the
// goal under the start key; a hit whose single move reached the target leaves the database as it
// is (the paper) unless learn_hits. Reaches from the database alone for `calfree eval`
// (DatabaseReacher: its database moves, no refinement) and streams SPSA iterations for tracking
// (track.on_miss: learner).
//
// Config keys, in this order: stop_J, J_unit_px, stop_ball (EndCondition); search_window,
// db_corrections (DatabaseMoves); max_iterations, learn_visited, length_unit_mm (Refinement);
// learn_hits, optimiser; broyden.* (BroydenKeys); spsa.* (SpsaKeys). Defaults, units, ranges and
// docs: the fields in this folder and in learning/, or `calfree reference`.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/reaching.hpp>
#include <calfree/params.hpp>

namespace calfree {

struct NeighbourSpsaParameters {
  EndCondition end;
  DatabaseMoves moves;
  Refinement refine;
  bool learn_hits = false;
  enum class Optimiser { Spsa, Broyden } optimiser = Optimiser::Spsa;
  BroydenKeys broyden;
  SpsaKeys spsa;
  static Fields<NeighbourSpsaParameters> fields();
  SpsaOptions spsa_options() const { return calfree::spsa_options(spsa, end, refine); }
  BroydenOptions broyden_options() const { return calfree::broyden_options(broyden, end, refine); }
};

class NeighbourSpsaLearner final : public Learner, public DatabaseReacher {
 public:
  using Parameters = NeighbourSpsaParameters;
  explicit NeighbourSpsaLearner(const Params& params) : parameters_(load<Parameters>(params)) {}
  explicit NeighbourSpsaLearner(const Parameters& parameters) : parameters_(parameters) {}
  const Parameters& parameters() const { return parameters_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;
  EpisodeResult do_reach(Environment& env, const Database& db, int max_moves) override;
  DatabaseReacher* do_database_reacher() override { return this; }
  std::unique_ptr<StreamingOptimiser> do_streaming_optimiser(std::uint64_t seed,
                                                             double settle_s) const override;

 private:
  Parameters parameters_;
};

}  // namespace calfree
