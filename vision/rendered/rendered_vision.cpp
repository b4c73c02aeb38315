#include "rendered_vision.hpp"

#include <calfree/robot.hpp>
#include <calfree/vision/geometry.hpp>

#include <optional>
#include <string>

namespace calfree {

namespace {

// load<Parameters>, then the checks across keys (or within a vector) the schema cannot state
RenderedParameters checked(const Params& p) {
  const auto c = load<RenderedParameters>(p);
  c.detector.check(p);
  const Vec3& bg = c.render_background_rgb;
  if ((bg.array() < 0).any() || (bg.array() > 1).any())
    p.fail("render.background_rgb", "each component must be within 0..1");
  return c;
}

vision::RenderOptions render_options(const RenderedParameters& c) {
  vision::RenderOptions o;
  o.ambient = static_cast<float>(c.render_ambient);
  o.background = c.render_background_rgb.cast<float>();
  o.sphere_slices = c.render_sphere_slices;
  o.tessellation_px = c.render_tessellation_px;
  return o;
}

SimScene* need_scene(Robot& robot) {
  SimScene* s = robot.scene();
  if (!s) throw ConfigError("vision 'rendered' needs a simulated robot; this robot has no scene");
  return s;
}
}  // namespace

Fields<RenderedParameters> RenderedParameters::fields() {
  using P = RenderedParameters;
  using namespace param;
  return list<P>(
      group("detector.", &P::detector, vision::DetectorConfig::fields()),
      field("render.ambient", &P::render_ambient, "",
            "ambient light 0..1; a point light at the camera adds the rest", 0, 1),
      field("render.background_rgb", &P::render_background_rgb, "", "clear colour, RGB 0..1"),
      field("render.sphere_slices", &P::render_sphere_slices, "",
            "tessellation of spheres and cylinders at most (slices around)", 8, 256),
      field("render.tessellation_px", &P::render_tessellation_px, "px",
            "each frame, spheres and cylinders get the fewest slices whose outline stays within "
            "this of the true one on screen (the markers; other shapes within 1 px, or this if "
            "larger)",
            0.01, 10),
      field("render.markers_only", &P::render_markers_only, "",
            "observe() draws only the boxes where a shape that can look like a marker (a lit "
            "shade of its colour in the detector's ranges) may appear, the rest being "
            "background: the detector's masks, and so every sighting, are those of the whole "
            "frame for a fraction of the cost; last_images() draws the whole frames (false: "
            "observe() does)"));
}

void RenderedVision::validate(const Params& params) { checked(params); }

RenderedVision::RenderedVision(const Params& params, const VisionContext& context)
    : RenderedVision(checked(params), context) {}

RenderedVision::RenderedVision(const Parameters& c, const VisionContext& context)
    : Vision(context.rig),
      rig_(context.rig),
      robot_(context.robot),
      scene_(need_scene(context.robot)),
      detector_(c.detector),
      renderer_(render_options(c)),
      markers_only_(c.render_markers_only),
      whole_(render_options(c)) {}

bool RenderedVision::marker_like(const Eigen::Vector3f& rgb) {
  for (const auto& [colour, like] : marker_like_)
    if (colour == rgb) return like;
  bool like = false;
  for (const auto& bgr : renderer_.lit_bgr(rgb)) like = like || detector_.matches(bgr);
  marker_like_.emplace_back(rgb, like);
  return like;
}

Observation RenderedVision::do_observe() {
  const std::vector<VisualShape> shapes = scene_->shapes();
  const Pose mount = scene_->mount_pose();
  Observation obs;
  obs.time_s = robot_.state().time_s;
  std::optional<std::array<vision::MarkerSphere, 2>> markers;  // only when one is not found
  std::vector<vision::PixelBox> boxes;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& camera = rig_.cameras[c];
    if (markers_only_) {
      boxes.clear();
      for (const VisualShape& s : shapes)
        if (marker_like(s.rgb))
          if (const auto box = renderer_.screen_box(s, camera, mount)) boxes.push_back(*box);
    }
    if (markers_only_)
      renderer_.render_bgra(shapes, camera, mount, frames_[c], boxes);
    else
      renderer_.render_bgra(shapes, camera, mount, frames_[c].bgra);
    obs.cameras[c] = detector_.detect(
        cv::Mat(camera.height, camera.width, CV_8UC4, frames_[c].bgra.data()), &camera);
    // a marker not found: the scene's geometry says why where it can (as `projected` would,
    // with its default min_visible), else the detector's own reason stays
    MarkerSighting* found[2] = {&obs.cameras[c].tip, &obs.cameras[c].target};
    for (int m = 0; m < 2; ++m) {
      if (found[m]->visible) continue;
      if (!markers) markers = vision::scene_markers(*scene_, shapes);
      const vision::MarkerSphere& s = (*markers)[m];
      std::string why =
          vision::why_unseen(rig_.cameras[c], mount, shapes, s.index, s.centre, s.radius,
                             vision::kDefaultNearMm, vision::kDefaultMinVisible);
      if (!why.empty()) found[m]->why = std::move(why);
    }
  }
  have_images_ = true;
  if (markers_only_) shapes_ = shapes, mount_ = mount;
  return obs;
}

bool RenderedVision::last_images(std::array<Image, 2>& out) const {
  if (!have_images_) return false;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& camera = rig_.cameras[c];
    // observe() drew only the marker boxes: the whole frame of the same scene, drawn now
    if (markers_only_) whole_.render_bgra(shapes_, camera, mount_, whole_frames_[c]);
    vision::bgra_to_image(markers_only_ ? whole_frames_[c] : frames_[c].bgra, camera.width,
                          camera.height, out[c]);
  }
  return true;
}

}  // namespace calfree
