#include "projected_vision.hpp"

#include <calfree/robot.hpp>
#include <calfree/vision/geometry.hpp>

#include <cmath>

namespace calfree {

Schema ProjectedVision::schema() {
  return {
      param::flag("occlusion", true, "markers hidden behind other shapes are not visible"),
      param::number("min_visible", 0.5, "",
                    "share of a marker (centre and 8 outline points) that must be unhidden", 0, 1),
      param::number("near_mm", 5, "mm", "markers closer to a camera than this are not visible", 0),
  };
}

ProjectedVision::ProjectedVision(const Params& params, const VisionContext& context)
    : rig_(context.rig),
      robot_(context.robot),
      scene_(context.robot.scene()),
      occlusion_(params.flag("occlusion")),
      min_visible_(params.number("min_visible")),
      near_mm_(params.number("near_mm")) {
  if (!scene_)
    throw ConfigError("vision 'projected' needs a simulated robot; this robot has no scene");
}

Observation ProjectedVision::observe() {
  shapes_ = scene_->shapes();
  const Pose mount = scene_->mount_pose();
  // marker spheres: from the shapes (for their radii); the scene's own centres win
  std::size_t tip_i = shapes_.size(), target_i = shapes_.size();
  for (std::size_t i = 0; i < shapes_.size(); ++i) {
    if (shapes_[i].role == "tip_marker" && tip_i == shapes_.size()) tip_i = i;
    if (shapes_[i].role == "target" && target_i == shapes_.size()) target_i = i;
  }
  const Vec3 tip = scene_->tip_marker(), target = scene_->target();
  const double tip_r = tip_i < shapes_.size() ? shapes_[tip_i].size.x() : 0.0;
  const double target_r = scene_->target_radius_mm();

  Observation obs;
  obs.time_s = robot_.state().time_s;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = rig_.cameras[c];
    const Vec3 eye = (mount * cam.mount).translation();
    auto sight = [&](const Vec3& centre, double radius, std::size_t self) {
      MarkerSighting s;
      const auto img = vision::project_sphere(cam, mount, centre, radius, near_mm_);
      if (!img || !img->inside(cam)) return s;
      if (occlusion_ &&
          vision::visible_fraction(shapes_, {self}, eye, centre, radius) < min_visible_)
        return s;
      s.visible = true;
      s.px = img->centre;
      s.radius_px = std::sqrt(img->area_px / M_PI);  // the silhouette's equivalent radius
      return s;
    };
    obs.cameras[c].tip = sight(tip, tip_r, tip_i);
    obs.cameras[c].target = sight(target, target_r, target_i);
  }
  return obs;
}

}  // namespace calfree
