#include "support.hpp"

#include <calfree/vision/detector.hpp>
#include <calfree/vision/geometry.hpp>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

namespace calfree::test {

Params make_params(const Schema& schema, const std::string& section,
                   const std::map<std::string, ParamValue>& overrides) {
  Params p(section);
  for (const ParamSpec& s : schema)
    if (s.fallback) p.set(s.key, {*s.fallback, "default", ""});
  for (const auto& [k, v] : overrides) p.set(k, {v, "test", ""});
  return p;
}

CameraRig standard_rig() {
  CameraRig rig;
  rig.cameras[0].mount = vision::look_at({-200, 100, 80}, {200, 0, 0});
  rig.cameras[1].mount = vision::look_at({-200, -100, 80}, {200, 0, 0});
  return rig;
}

CameraRig random_rig(Rng& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  for (int c = 0; c < 2; ++c) {
    const double side = c == 0 ? 1 : -1;
    const Vec3 eye(-180 + 60 * u(rng), side * (100 + 50 * u(rng)), 60 + 50 * u(rng));
    const Vec3 look(200 + 100 * u(rng), 60 * u(rng), -20 + 40 * u(rng));
    rig.cameras[c].mount = vision::look_at(eye, look);
  }
  return rig;
}

VisualShape sphere(const Vec3& centre, double radius, Eigen::Vector3f rgb, std::string role) {
  VisualShape s;
  s.kind = VisualShape::Kind::Sphere;
  s.size = Vec3::Constant(radius);
  s.pose = Pose(Eigen::Translation3d(centre));
  s.rgb = rgb;
  s.role = std::move(role);
  return s;
}

VisualShape box(const Vec3& centre, const Vec3& size, Eigen::Vector3f rgb, std::string role) {
  VisualShape s;
  s.kind = VisualShape::Kind::Box;
  s.size = size;
  s.pose = Pose(Eigen::Translation3d(centre));
  s.rgb = rgb;
  s.role = std::move(role);
  return s;
}

SceneRobot::SceneRobot(Vec3 tip, Vec3 target) : tip_(tip), target_(target) {}

RobotState SceneRobot::do_state() {
  RobotState s;
  s.tip_mm = tip_;
  s.time_s = time_;
  return s;
}

MoveResult SceneRobot::do_home() { return {MoveStatus::Reached, tip_, tip_, 0, ""}; }

MoveResult SceneRobot::do_move_by(const Vec3& d) {
  tip_ += d;
  time_ += 0.5;
  return {MoveStatus::Reached, tip_, tip_, 0, ""};
}

std::vector<VisualShape> SceneRobot::shapes() const {
  std::vector<VisualShape> out;
  out.push_back(box(tip_ - Vec3(110, 0, 0), {10, 60, 60}, {0.35f, 0.35f, 0.4f}, "tool"));
  VisualShape rod;
  rod.kind = VisualShape::Kind::Cylinder;
  rod.size = Vec3(6, 6, 100);
  rod.pose = Pose(Eigen::Translation3d(tip_ - Vec3(55, 0, 0)) *
                  Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  rod.rgb = {0.3f, 0.3f, 0.3f};
  rod.role = "tool_rod";
  out.push_back(rod);
  out.push_back(sphere(tip_, marker_radius, {1, 1, 1}, "tip_marker"));
  out.push_back(sphere(target_, target_radius, {0.9f, 0.05f, 0.05f}, "target"));
  out.insert(out.end(), extra.begin(), extra.end());
  return out;
}

bool fully_in_view(const SimScene& scene, const CameraModel& cam, const std::string& role,
                   const std::vector<std::string>& allowed) {
  const auto shapes = scene.shapes();
  std::vector<std::size_t> ignore;
  const VisualShape* self = nullptr;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (shapes[i].role == role && !self) {
      self = &shapes[i];
      ignore.push_back(i);
    }
    if (std::find(allowed.begin(), allowed.end(), shapes[i].role) != allowed.end())
      ignore.push_back(i);
  }
  if (!self) return false;
  const Pose mount = scene.mount_pose();
  const Vec3 c = self->pose.translation();
  const double r = self->size.x();
  const auto img = vision::project_sphere(cam, mount, c, r);
  if (!img || !img->inside(cam, 1.0)) return false;
  const Vec3 eye = (mount * cam.mount).translation();
  return vision::visible_fraction(shapes, ignore, eye, c, r, 32, 0.99) == 1.0;
}

void compare_once(Vision& rendered, Vision& projected, const SimScene& scene, const CameraRig& rig,
                  Agreement& a) {
  ++a.samples;
  for (int c = 0; c < 2; ++c) {
    if (!fully_in_view(scene, rig.cameras[c], "target")) return;
    if (!fully_in_view(scene, rig.cameras[c], "tip_marker", {"tool_rod"})) return;
  }
  const Observation r = rendered.observe(), p = projected.observe();
  ++a.compared;
  if (!r.complete() || !p.complete()) {
    ++a.rendered_missed;
    return;
  }
  for (int c = 0; c < 2; ++c) {
    const double dt = (r.cameras[c].tip.px - p.cameras[c].tip.px).norm();
    const double dg = (r.cameras[c].target.px - p.cameras[c].target.px).norm();
    a.max_tip_px = std::max(a.max_tip_px, dt);
    a.max_target_px = std::max(a.max_target_px, dg);
    a.sum_tip_px += dt;
    a.sum_target_px += dg;
    if (std::getenv("CALFREE_AGREEMENT_DUMP") && (dt > 1 || dg > 1)) {
      std::array<Image, 2> im;
      rendered.last_images(im);
      const std::string f = "/tmp/agreement_" + std::to_string(a.samples) + "_" + "AB"[c] + ".png";
      cv::imwrite(f, vision::as_mat(im[c]));
      std::printf("dump %s: tip %.2f target %.2f px; target r %.1f,%.1f p %.1f,%.1f\n", f.c_str(),
                  dt, dg, r.cameras[c].target.px.x(), r.cameras[c].target.px.y(),
                  p.cameras[c].target.px.x(), p.cameras[c].target.px.y());
    }
  }
}

}  // namespace calfree::test
