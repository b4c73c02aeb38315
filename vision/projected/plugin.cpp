#include <calfree/plugin.hpp>

#include "projected_vision.hpp"

CALFREE_REGISTER_VISION(calfree::ProjectedVision, "projected", "1.0.0",
                        "exact pinhole projection of the simulated scene's markers (no image)")
