#include <calfree/plugin.hpp>

#include "rendered_vision.hpp"

CALFREE_REGISTER_VISION(calfree::RenderedVision, "rendered", "1.0.0",
                        "OSMesa rendering of the simulated scene plus colour-marker detection")
