// database_only: the real-time mode. One move by the exact datum or the nearest one in the
// search area, one observation; no exploration and no learning; nothing found is a miss.
// Config keys: calfree::learner_schema(Strategy::DatabaseOnly) (stop_J, search_window).
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/strategy.hpp>
#include <calfree/params.hpp>

namespace calfree {

class DatabaseOnlyLearner final : public Learner {
 public:
  static Schema schema();
  explicit DatabaseOnlyLearner(const Params& params);
  explicit DatabaseOnlyLearner(const LearnerOptions& options) : options_(options) {}
  const LearnerOptions& options() const { return options_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;

 private:
  LearnerOptions options_;
};

}  // namespace calfree
