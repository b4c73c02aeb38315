// The `spsa` learner plugin: the class lives in spsa_learner.hpp (calfree_spsa_impl).
#include "spsa_learner.hpp"

#include <calfree/plugin.hpp>

CALFREE_REGISTER_LEARNER(
    calfree::SpsaLearner, "spsa", "1.0.0",
    "SPSA from the start position every episode (pattern cold); stores the converged deviation")
