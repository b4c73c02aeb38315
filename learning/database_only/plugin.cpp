// The `database_only` learner plugin: the class lives in database_only_learner.hpp
// (calfree_database_only_impl).
#include "database_only_learner.hpp"

#include <calfree/plugin.hpp>

CALFREE_REGISTER_LEARNER(
    calfree::DatabaseOnlyLearner, "database_only", "1.0.0",
    "real-time mode: one move by the database's exact or nearest datum, no learning")
