#include "rendered_vision.hpp"

#include <calfree/robot.hpp>
#include <calfree/vision/geometry.hpp>

#include <optional>
#include <string>

namespace calfree {

namespace {

vision::RenderOptions render_options(const Params& p) {
  vision::RenderOptions o;
  o.ambient = static_cast<float>(p.number("render.ambient"));
  const Vec3 bg = p.vec3("render.background_rgb");
  if ((bg.array() < 0).any() || (bg.array() > 1).any())
    p.fail("render.background_rgb", "each component must be within 0..1");
  o.background = bg.cast<float>();
  o.sphere_slices = static_cast<int>(p.integer("render.sphere_slices"));
  o.tessellation_px = p.number("render.tessellation_px");
  return o;
}

SimScene* need_scene(Robot& robot) {
  SimScene* s = robot.scene();
  if (!s) throw ConfigError("vision 'rendered' needs a simulated robot; this robot has no scene");
  return s;
}
}  // namespace

Schema RenderedVision::schema() {
  Schema s = vision::DetectorConfig::schema("detector.");
  const vision::RenderOptions d;
  s.push_back(param::number("render.ambient", d.ambient, "",
                            "ambient light 0..1; a point light at the camera adds the rest", 0, 1));
  s.push_back(param::vec3("render.background_rgb", d.background.cast<double>(), "",
                          "clear colour, RGB 0..1"));
  s.push_back(param::integer("render.sphere_slices", d.sphere_slices, "",
                             "tessellation of spheres and cylinders at most (slices around)", 8,
                             256));
  s.push_back(param::number("render.tessellation_px", d.tessellation_px, "px",
                            "each frame, spheres and cylinders get the fewest slices whose "
                            "outline stays within this of the true one on screen (the markers; "
                            "other shapes within 1 px, or this if larger)",
                            0.01, 10));
  s.push_back(param::flag("render.markers_only", true,
                          "observe() draws only the boxes where a shape that can look like a "
                          "marker (a lit shade of its colour in the detector's ranges) may "
                          "appear, the rest being background: the detector's masks, and so "
                          "every sighting, are those of the whole frame for a fraction of the "
                          "cost; last_images() draws the whole frames (false: observe() does)"));
  return s;
}

void RenderedVision::validate(const Params& params) {
  vision::DetectorConfig::from_params(params, "detector.");
  render_options(params);
}

RenderedVision::RenderedVision(const Params& params, const VisionContext& context)
    : Vision(context.rig),
      rig_(context.rig),
      robot_(context.robot),
      scene_(need_scene(context.robot)),
      detector_(vision::DetectorConfig::from_params(params, "detector.")),
      renderer_(render_options(params)),
      markers_only_(params.flag("render.markers_only")),
      whole_(render_options(params)) {}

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
