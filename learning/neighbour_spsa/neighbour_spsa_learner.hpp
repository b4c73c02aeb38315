// neighbour_spsa: the paper's three movement patterns (Fig. 7): a datum for the key -> move
// by it; a datum in the search area -> move by it, then SPSA; none -> SPSA from the start.
// Config keys: calfree::learner_schema(Strategy::NeighbourSpsa), documented in
// learning/include/calfree/learning/strategy.hpp.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/strategy.hpp>
#include <calfree/params.hpp>

namespace calfree {

class NeighbourSpsaLearner final : public Learner {
 public:
  static Schema schema();
  explicit NeighbourSpsaLearner(const Params& params);
  explicit NeighbourSpsaLearner(const LearnerOptions& options) : options_(options) {}
  const LearnerOptions& options() const { return options_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;

 private:
  LearnerOptions options_;
};

}  // namespace calfree
