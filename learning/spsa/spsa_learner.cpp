#include "spsa_learner.hpp"

namespace calfree {

Schema SpsaLearner::schema() { return learner_schema(Strategy::Spsa); }

SpsaLearner::SpsaLearner(const Params& params)
    : options_(learner_options(params, Strategy::Spsa)) {}

EpisodeResult SpsaLearner::do_run(Environment& env, const Database& db, Rng& rng) {
  return run_episode(Strategy::Spsa, options_, env, db, rng);
}

}  // namespace calfree
