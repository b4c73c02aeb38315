// LiveView: an OpenCV (highgui) window for people at the robot: camera A and camera B side by
// side, the grid centred on the tip (the cell of the key is (0, 0) at the tip, x right, y up),
// the tip and target detections, d1, d2, the key and J. Backends without images (projected)
// get a dark canvas with the same overlay.
//
// Without a display (no DISPLAY / WAYLAND_DISPLAY, or an X server that does not answer) it
// logs one message and does nothing, so `--view` is harmless on a headless machine.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/vision.hpp>

#include <opencv2/core.hpp>

#include <array>
#include <string>

namespace calfree::vision {

class LiveView {
 public:
  // Opens the window (or, without a display, logs why not).
  explicit LiveView(const CameraRig& rig, std::string title = "calfree cameras (A | B)");
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  // True when a window is open.
  bool active() const { return active_; }
  // Shows the vision's last images with the overlay for `obs`. Returns false once the user
  // closed the window or pressed Esc or q (the caller may stop the run); true otherwise, also
  // when inactive.
  bool show(const Vision& vision, const Observation& obs);
  bool show(const std::array<Image, 2>* images, const Observation& obs);

  // The picture the window shows (also without a display): both cameras side by side, scaled
  // by `scale`, with the overlay. `images` may be null (dark canvases).
  static cv::Mat compose(const CameraRig& rig, const std::array<Image, 2>* images,
                         const Observation& obs, int scale = 2);

  // Whether a window could be shown here (a display is set and answers).
  static bool display_available(std::string* why = nullptr);

 private:
  CameraRig rig_;
  std::string title_;
  bool active_ = false;
};

}  // namespace calfree::vision
