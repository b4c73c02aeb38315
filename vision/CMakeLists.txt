# vision/: marker detection and the camera backends (rendered, projected, captured), each a plugin.
