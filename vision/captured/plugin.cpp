#include <calfree/plugin.hpp>

#include "captured_vision.hpp"

CALFREE_REGISTER_VISION(calfree::CapturedVision, "captured", "1.0.0",
                        "two cameras via OpenCV VideoCapture (devices, MJPEG URLs, files, image "
                        "sequences) plus colour-marker detection")
