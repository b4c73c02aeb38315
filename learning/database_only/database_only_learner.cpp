#include "database_only_learner.hpp"

namespace calfree {

Fields<DatabaseOnlyParameters> DatabaseOnlyParameters::fields() {
  using P = DatabaseOnlyParameters;
  using namespace param;
  return list<P>(group("", &P::end, EndCondition::fields()),
                 group("", &P::moves, DatabaseMoves::fields()));
}

EpisodeResult DatabaseOnlyLearner::do_run(Environment& env, const Database& db, Rng&) {
  return reach_from_database(env, db, parameters_.moves, parameters_.end);
}

EpisodeResult DatabaseOnlyLearner::do_reach(Environment& env, const Database& db, int max_moves) {
  return reach_from_database(env, db, parameters_.moves.at_most(max_moves), parameters_.end);
}

}  // namespace calfree
