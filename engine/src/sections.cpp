#include <calfree/engine/sections.hpp>

#include <cmath>

namespace calfree::engine {
namespace {

Schema camera_keys(const std::string& cam, const Vec3& position) {
  const std::string name = cam == "a" ? "camera A" : "camera B";
  return {
      param::vec3(cam + ".position_mm", position, "mm",
                  name + " position in the robot's camera mount frame (origin at the tip marker)"),
      param::vec3(cam + ".look_at_mm", {300, 0, 0}, "mm",
                  "point in the mount frame that " + name + " looks at (its optical axis)"),
      param::vec3(cam + ".up", {0, 0, 1}, "",
                  "direction in the mount frame that appears upwards in " + name + "'s image"),
      param::number(cam + ".fov_deg", 60, "deg", "vertical field of view of " + name, 1, 170),
  };
}

Schema cameras_schema() {
  Schema s = {
      param::integer("width", 320, "px", "image width of both cameras", 16, 8192),
      param::integer("height", 240, "px", "image height of both cameras", 16, 8192),
      param::integer("grid.rows", 13, "cells", "grid rows the image is divided into (paper: 13)", 1,
                     1000),
      param::integer("grid.cols", 20, "cells", "grid columns the image is divided into (paper: 20)",
                     1, 1000),
  };
  for (auto& k : camera_keys("a", {-150, 100, 80})) s.push_back(k);
  for (auto& k : camera_keys("b", {-150, -100, 80})) s.push_back(k);
  return s;
}

}  // namespace

const std::map<std::string, Schema>& engine_sections() {
  static const std::map<std::string, Schema> sections = {
      {"cameras", cameras_schema()},
      {"database",
       {param::text("path", "out/calfree.db",
                    "database file (SQLite), relative to the working directory")}},
      {"targets",
       {param::vec3("min_mm", {600, -200, 450}, "mm",
                    "lower corner of the box targets are drawn from, robot base frame"),
        param::vec3("max_mm", {900, 200, 750}, "mm",
                    "upper corner of the box targets are drawn from, robot base frame")}},
      {"episode",
       {param::integer("max_moves", 300, "", "moves one episode may make", 1, 1e6),
        param::integer("max_observations", 600, "", "observations one episode may make", 1, 1e6)}},
  };
  return sections;
}

const std::map<std::string, PluginKind>& plugin_sections() {
  static const std::map<std::string, PluginKind> sections = {{"robot", PluginKind::Robot},
                                                             {"vision", PluginKind::Vision},
                                                             {"learner", PluginKind::Learner}};
  return sections;
}

namespace {
Pose camera_pose(const Params& p, const std::string& cam) {
  const Vec3 position = p.vec3(cam + ".position_mm");
  const Vec3 target = p.vec3(cam + ".look_at_mm");
  const Vec3 up = p.vec3(cam + ".up");
  const Vec3 z = target - position;
  if (z.norm() < 1e-6) p.fail(cam + ".look_at_mm", "must differ from position_mm");
  const Vec3 zn = z.normalized();
  const Vec3 x = zn.cross(up);
  if (up.norm() < 1e-9 || x.norm() < 1e-6 * up.norm())
    p.fail(cam + ".up", "must not be parallel to the viewing direction");
  // camera frame: x right, y down, z forward
  Eigen::Matrix3d r;
  r.col(0) = x.normalized();
  r.col(2) = zn;
  r.col(1) = zn.cross(r.col(0));
  Pose pose = Pose::Identity();
  pose.linear() = r;
  pose.translation() = position;
  return pose;
}
}  // namespace

CameraRig make_rig(const Params& p) {
  CameraRig rig;
  rig.grid.rows = static_cast<int>(p.integer("grid.rows"));
  rig.grid.cols = static_cast<int>(p.integer("grid.cols"));
  const char* names[2] = {"a", "b"};
  for (int i = 0; i < 2; ++i) {
    CameraModel& c = rig.cameras[i];
    c.width = static_cast<int>(p.integer("width"));
    c.height = static_cast<int>(p.integer("height"));
    c.fov_y_deg = p.number(std::string(names[i]) + ".fov_deg");
    c.mount = camera_pose(p, names[i]);
  }
  return rig;
}

EpisodeLimits make_limits(const Params& p) {
  return EpisodeLimits{static_cast<int>(p.integer("max_moves")),
                       static_cast<int>(p.integer("max_observations"))};
}

}  // namespace calfree::engine
