#include "projected_vision.hpp"

#include <calfree/robot.hpp>
#include <calfree/vision/geometry.hpp>

#include <cmath>

namespace calfree {

Fields<ProjectedParameters> ProjectedParameters::fields() {
  using P = ProjectedParameters;
  using namespace param;
  return {
      field("occlusion", &P::occlusion, "", "markers hidden behind other shapes are not visible"),
      field("min_visible", &P::min_visible, "",
            "share of a marker (centre and 8 outline points) that must be unhidden", 0, 1),
      field("near_mm", &P::near_mm, "mm", "markers closer to a camera than this are not visible",
            0),
  };
}

ProjectedVision::ProjectedVision(const Params& params, const VisionContext& context)
    : Vision(context.rig),
      rig_(context.rig),
      robot_(context.robot),
      scene_(context.robot.scene()),
      cfg_(load<Parameters>(params)) {
  if (!scene_)
    throw ConfigError("vision 'projected' needs a simulated robot; this robot has no scene");
}

Observation ProjectedVision::do_observe() {
  shapes_ = scene_->shapes();
  const Pose mount = scene_->mount_pose();
  // marker spheres: from the shapes (for their radii); the scene's own centres win
  const auto markers = vision::scene_markers(*scene_, shapes_);
  Observation obs;
  obs.time_s = robot_.state().time_s;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = rig_.cameras[c];
    auto sight = [&](const vision::MarkerSphere& m) {
      MarkerSighting s;
      std::optional<vision::SphereImage> img;
      s.why = vision::why_unseen(cam, mount, shapes_, m.index, m.centre, m.radius, cfg_.near_mm,
                                 cfg_.occlusion ? cfg_.min_visible : 0.0, &img);
      if (!s.why.empty()) return s;
      s.visible = true;
      s.px = img->centre;
      s.radius_px = std::sqrt(img->area_px / M_PI);  // the silhouette's equivalent radius
      return s;
    };
    obs.cameras[c].tip = sight(markers[0]);
    obs.cameras[c].target = sight(markers[1]);
  }
  return obs;
}

}  // namespace calfree
