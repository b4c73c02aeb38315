#include "neighbour_spsa_learner.hpp"

namespace calfree {

Schema NeighbourSpsaLearner::schema() { return learner_schema(Strategy::NeighbourSpsa); }

NeighbourSpsaLearner::NeighbourSpsaLearner(const Params& params)
    : options_(learner_options(params, Strategy::NeighbourSpsa)) {}

EpisodeResult NeighbourSpsaLearner::do_run(Environment& env, const Database& db, Rng& rng) {
  return run_episode(Strategy::NeighbourSpsa, options_, env, db, rng);
}

}  // namespace calfree
