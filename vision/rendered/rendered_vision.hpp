// rendered: renders the robot's simulated scene from both cameras offscreen with OSMesa (no
// display), then finds the markers with the MarkerDetector, as a real camera pipeline would.
//
// The images (BGR, top row first) behind the last observation are available through
// last_images() for recording (--save-frames) and the live view. One GL context per object
// (vision::SceneRenderer), so separate RenderedVision objects may run in separate threads.
// time_s is the robot's time. A marker the detector does not find says why: the scene's geometry
// (vision::why_unseen, as `projected` with its defaults: behind the camera, out of the image,
// hidden behind a shape) where it explains it, else the detector's reason (too small, not
// detected).
//
// Config keys of `vision: {plugin: rendered, ...}` (the cameras come from the `cameras` section):
// the members of RenderedParameters below, each key the member's name with `.` for the first `_`
// (render.ambient is render_ambient; detector.* the DetectorConfig's, vision/detector.hpp), its
// default the member's initializer; their units, ranges and docs are RenderedParameters::fields()
// (rendered_vision.cpp), from which the schema and docs/config.md come.
//
// render.markers_only: observe() draws only the pixels where a shape that can look like a marker
// (some lit shade of its colour lies in the detector's tip or target range: the markers, a white
// link) may appear, the boxes around those shapes; the rest of the frame is the background. The
// detector's masks, and so every sighting, are then exactly those of the whole frame, for a
// fraction of the fill (tests/vision/rendered). last_images() draws the whole frames of the same
// instant. false: observe() draws them.
#pragma once

#include <calfree/params.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision.hpp>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/renderer.hpp>

#include <array>
#include <utility>
#include <vector>

namespace calfree {

struct RenderedParameters {
  vision::DetectorConfig detector;
  double render_ambient = vision::RenderOptions{}.ambient;                         // 0..1
  Vec3 render_background_rgb = vision::RenderOptions{}.background.cast<double>();  // RGB 0..1
  int render_sphere_slices = vision::RenderOptions{}.sphere_slices;
  double render_tessellation_px = vision::RenderOptions{}.tessellation_px;
  bool render_markers_only = true;
  static Fields<RenderedParameters> fields();
};

class RenderedVision final : public Vision {
 public:
  using Parameters = RenderedParameters;
  // The detector's colour bands and the render options; renders nothing (calfree check).
  static void validate(const Params& params);
  // Throws ConfigError when the robot has no simulated scene, BackendError when OSMesa fails.
  RenderedVision(const Params& params, const VisionContext& context);

  bool last_images(std::array<Image, 2>& out) const override;

 protected:
  Observation do_observe() override;

 private:
  RenderedVision(const Parameters& c, const VisionContext& context);

  CameraRig rig_;
  Robot& robot_;
  SimScene* scene_;
  vision::MarkerDetector detector_;
  vision::SceneRenderer renderer_;
  // Whether some lit shade of `rgb` lies in the detector's ranges (cached per colour).
  bool marker_like(const Eigen::Vector3f& rgb);

  bool markers_only_ = true;
  // each camera's last frame as GL drew it (B G R A); last_images() converts on request
  std::array<vision::BoxedFrame, 2> frames_;
  bool have_images_ = false;
  // markers_only: the scene of the last observe(), which last_images() draws whole
  std::vector<VisualShape> shapes_;
  Pose mount_ = Pose::Identity();
  mutable vision::SceneRenderer whole_;
  mutable std::array<std::vector<std::uint8_t>, 2> whole_frames_;
  std::vector<std::pair<Eigen::Vector3f, bool>> marker_like_;
};

}  // namespace calfree
