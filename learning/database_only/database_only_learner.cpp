#include "database_only_learner.hpp"

namespace calfree {

Schema DatabaseOnlyLearner::schema() { return learner_schema(Strategy::DatabaseOnly); }

DatabaseOnlyLearner::DatabaseOnlyLearner(const Params& params)
    : options_(learner_options(params, Strategy::DatabaseOnly)) {}

EpisodeResult DatabaseOnlyLearner::do_run(Environment& env, const Database& db, Rng& rng) {
  return run_episode(Strategy::DatabaseOnly, options_, env, db, rng);
}

}  // namespace calfree
