// The vision plugin kind: the two hand-eye cameras. Each observation says where the white tip
// marker and the red target are in camera A and camera B. Backends: rendered (OSMesa + marker
// detection), projected (exact pinhole projection of the simulated scene), captured (OpenCV
// VideoCapture: devices, files, image sequences, MJPEG URLs).
//
// Thread rules: one Vision is used by one thread at a time; separate Vision objects may run in
// separate threads at once (each rendered backend owns its GL context).
//
// What the engine calls when: the factory once per session, after the robot's (pretraining:
// once per worker thread); observe() at every Environment::observe() of an episode and once per
// control cycle of `calfree track`; it blocks until both cameras' frames are in. Units: pixels
// (u right, v down), times on the robot's clock (s). Errors: a marker not found is not visible,
// with a reason (MarkerSighting::why), never an exception; BackendError only for a source that
// fails beyond its retries; the factory throws ConfigError for a rig it cannot serve (`rendered`
// and `projected` on a robot without a scene).
//
// Enforced (Vision::observe() over the backend's do_observe(), for every backend): a marker
// reported visible sits at a finite pixel inside its camera's image (0 <= u <= width,
// 0 <= v <= height) with a finite radius_px and area_px >= 0; time_s is finite and each
// frame_time_s finite or NaN. The image sizes are the rig's: a backend's constructor hands the
// rig of its VisionContext to the base, Vision(context.rig). An observation that breaks this
// throws PluginFault (types.hpp): the episode fails, `calfree track` counts the cycle as a lost
// view; the job goes on.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/types.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace calfree {

class Robot;

struct MarkerSighting {
  bool visible = false;    // false: not found; px is then meaningless (never a guess)
  Vec2 px = Vec2::Zero();  // centroid, image pixels (u right, v down), sub-pixel
  double area_px = 0;      // blob area in pixels (0 for projected)
  // Apparent radius of the marker's silhouette, px (the sphere fit, else sqrt(area / pi)); 0 when
  // the backend cannot tell. Image data only: the end condition relative to the ball uses it.
  double radius_px = 0;
  // Why the marker is not seen, empty when visible: "KIND" or "KIND (DETAIL)", e.g. "hidden behind
  // the tool (22 % of it in view)", "out of the image, past the left edge (at (-35.2, 120.0)
  // px)", "behind the camera", "too small (a blob of 8 px, min_area_px 12)", "not detected (no
  // blob of its colour in the image)" (what a camera without a scene can say). KIND (why_kind) is
  // stable, for counting; DETAIL (pixels, sizes) is for people.
  std::string why = {};  // (initialised: aggregate initialisers may leave it out)
};

// The stable part of a MarkerSighting::why: the text before " (".
inline std::string why_kind(const std::string& why) { return why.substr(0, why.find(" (")); }

struct CameraView {
  MarkerSighting tip;
  MarkerSighting target;
};

struct Observation {
  std::array<CameraView, 2> cameras;  // A, B
  double time_s = 0;                  // robot time of the observation
  // When camera A's and camera B's images were taken, s on the clock of time_s; NaN where the
  // backend does not say (the simulated cameras take both at time_s).
  std::array<double, 2> frame_time_s{std::numeric_limits<double>::quiet_NaN(),
                                     std::numeric_limits<double>::quiet_NaN()};
  // Both markers seen in both cameras: only then are a key and J defined.
  bool complete() const {
    return cameras[0].tip.visible && cameras[0].target.visible && cameras[1].tip.visible &&
           cameras[1].target.visible;
  }
  // J = d1 + d2: image distance tip-target in camera A plus in camera B, px. Needs complete().
  double J() const {
    return (cameras[0].target.px - cameras[0].tip.px).norm() +
           (cameras[1].target.px - cameras[1].tip.px).norm();
  }
  // The target's image offsets from the tip, (A x, A y, B x, B y) px. Needs complete().
  Vec4 offsets_px() const {
    const Vec2 a = cameras[0].target.px - cameras[0].tip.px;
    const Vec2 b = cameras[1].target.px - cameras[1].tip.px;
    return Vec4(a.x(), a.y(), b.x(), b.y());
  }
  // The target ball's apparent radius in A plus in B, px; 0 unless both are known.
  double target_radius_sum_px() const {
    const double a = cameras[0].target.radius_px, b = cameras[1].target.radius_px;
    return a > 0 && b > 0 ? a + b : 0.0;
  }
};

// What `obs` does not see, one entry per marker per camera, camera A first: "target in camera A
// hidden behind the tool", "tip marker in camera B out of the image, past the left edge (at
// (-35.2, 120.0) px)"; `kinds_only` drops the details (why_kind), for counting. A sighting with
// no why (a backend that does not say) is "not seen (the vision backend gives no reason)". Empty
// when complete().
std::vector<std::string> unseen_markers(const Observation& obs, bool kinds_only = false);

// An 8-bit BGR image, row-major, top row first (OpenCV's CV_8UC3 layout).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> bgr;
  bool empty() const { return bgr.empty(); }
};

// Context the engine gives a vision factory: the camera rig from the config's `cameras` section
// and the robot the cameras ride on (ask robot.scene() for the simulated scene).
struct VisionContext {
  const CameraRig& rig;
  Robot& robot;
};

class Vision {
 public:
  virtual ~Vision() = default;
  // Takes one fresh observation (blocks for the frames; captured drains driver buffers so the
  // frames are new): the backend's do_observe(), checked (above). Throws BackendError when a
  // source fails beyond its retry budget, PluginFault when the backend's observation breaks the
  // contract.
  Observation observe();
  // The images behind the last observation, for recording and the live view. Backends without
  // images (projected) return false.
  virtual bool last_images(std::array<Image, 2>& out) const {
    (void)out;
    return false;
  }

 protected:
  // `rig`: the cameras whose images observe() checks sightings against (a backend passes its
  // VisionContext's rig).
  explicit Vision(const CameraRig& rig);
  // What each backend implements, called only through observe().
  virtual Observation do_observe() = 0;

 private:
  std::array<CameraModel, 2> cameras_;
};

}  // namespace calfree
