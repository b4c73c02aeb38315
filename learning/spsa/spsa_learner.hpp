// spsa: the paper's distance optimisation from scratch in every episode (pattern cold).
// Stores the converged deviation under the start key (and, with learn_visited, one sample per
// visited position). Config keys: calfree::learner_schema(Strategy::Spsa), documented in
// learning/include/calfree/learning/strategy.hpp.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/strategy.hpp>
#include <calfree/params.hpp>

namespace calfree {

class SpsaLearner final : public Learner {
 public:
  static Schema schema();
  explicit SpsaLearner(const Params& params);
  explicit SpsaLearner(const LearnerOptions& options) : options_(options) {}
  const LearnerOptions& options() const { return options_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;

 private:
  LearnerOptions options_;
};

}  // namespace calfree
