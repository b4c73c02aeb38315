// The `neighbour_spsa` learner plugin: the class lives in neighbour_spsa_learner.hpp
// (calfree_neighbour_spsa_impl).
#include "neighbour_spsa_learner.hpp"

#include <calfree/plugin.hpp>

CALFREE_REGISTER_LEARNER(
    calfree::NeighbourSpsaLearner, "neighbour_spsa", "1.0.0",
    "the paper's three movement patterns: database hit, neighbour then SPSA, or SPSA from scratch")
