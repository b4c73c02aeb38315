// projected: the two cameras as exact pinhole projections of the simulated scene; no image, no
// detector. Fast and exact, for tests and fast pretraining.
//
// Each marker's position is the centre of its silhouette ellipse (vision/geometry.hpp), the
// point a blob detector measures (off-axis it differs from the projection of the sphere's centre
// by up to a few pixels). A marker is visible when
//   - the whole sphere lies in front of the camera,
//   - its silhouette's centre lies inside the image (as the rendered cameras' detector, whose
//     sphere fit finds a ball the border cuts from the rest of its outline), and
//   - (occlusion: true) at least min_visible of it is not hidden by other shapes (sampled at its
//     centre and 8 points round its outline; vision::visible_fraction). The tool rod in front
//     of the tip marker hides a little of it; the detector's sphere fit still finds its centre.
// radius_px is the silhouette's equivalent radius, sqrt(area / pi) of its ellipse, as the
// detector's sphere fit reports it. area_px is 0 (vision.hpp). time_s is the robot's time. A marker not visible says why
// (MarkerSighting::why, from vision::why_unseen, the test above): behind the camera, out of the
// image past which edge, or hidden behind which shape.
//
// Config keys of `vision: {plugin: projected, ...}` (the cameras come from the `cameras`
// section): the members of ProjectedParameters below, each key the member's name, its default
// the member's initializer; their units, ranges and docs are ProjectedParameters::fields()
// (projected_vision.cpp), from which the schema and docs/config.md come.
#pragma once

#include <calfree/params.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision.hpp>
#include <calfree/vision/geometry.hpp>

namespace calfree {

struct ProjectedParameters {
  bool occlusion = true;  // markers hidden behind other shapes are not visible
  double min_visible = vision::kDefaultMinVisible;  // share of a marker that must be unhidden
  double near_mm = vision::kDefaultNearMm;          // a marker closer to the camera is not visible
  static Fields<ProjectedParameters> fields();
};

class ProjectedVision final : public Vision {
 public:
  using Parameters = ProjectedParameters;
  // Throws ConfigError when the robot has no simulated scene.
  ProjectedVision(const Params& params, const VisionContext& context);

 protected:
  Observation do_observe() override;

 private:
  CameraRig rig_;
  Robot& robot_;
  SimScene* scene_;
  Parameters cfg_;
  std::vector<VisualShape> shapes_;
};

}  // namespace calfree
