#include <calfree/engine/sections.hpp>

namespace calfree::engine {

const std::map<std::string, Schema>& engine_sections() {
  static const std::map<std::string, Schema> sections = [] {
    std::map<std::string, Schema> out;
    std::apply(
        [&out](const auto&... section) {
          (out.emplace(std::decay_t<decltype(section)>::kSection,
                       schema_of<std::decay_t<decltype(section)>>()),
           ...);
        },
        EngineSections{});
    return out;
  }();
  return sections;
}

const std::map<std::string, PluginKind>& plugin_sections() {
  static const std::map<std::string, PluginKind> sections = {{"robot", PluginKind::Robot},
                                                             {"vision", PluginKind::Vision},
                                                             {"learner", PluginKind::Learner}};
  return sections;
}

namespace {
Pose camera_pose(const CameraParameters& c, const Params& p, const std::string& cam) {
  const Vec3 z = c.look_at_mm - c.position_mm;
  if (z.norm() < 1e-6) p.fail(cam + ".look_at_mm", "must differ from position_mm");
  const Vec3 zn = z.normalized();
  const Vec3 x = zn.cross(c.up);
  if (c.up.norm() < 1e-9 || x.norm() < 1e-6 * c.up.norm())
    p.fail(cam + ".up", "must not be parallel to the viewing direction");
  // camera frame: x right, y down, z forward
  Eigen::Matrix3d r;
  r.col(0) = x.normalized();
  r.col(2) = zn;
  r.col(1) = zn.cross(r.col(0));
  Pose pose = Pose::Identity();
  pose.linear() = r;
  pose.translation() = c.position_mm;
  return pose;
}
}  // namespace

void check_engine_section(const std::string& name, const Params& params) {
  if (name == TargetsSection::kSection) {
    const auto t = load<TargetsSection>(params);
    if ((t.min_mm.array() > t.max_mm.array()).any())
      params.fail("max_mm", "must not be below min_mm on any axis");
  } else if (name == TrackSection::kSection) {
    const auto path = load<TrackSection>(params).path;
    const auto& w = path.waypoints_mm;
    if (path.trajectory == "waypoints" && (w.size() < 6 || w.size() % 3 != 0))
      params.fail("waypoints_mm", "needs at least two points, three numbers (x, y, z) each");
  }
}

CameraRig make_rig(const Params& p) {
  const auto s = load<CamerasSection>(p);
  CameraRig rig;
  rig.grid = s.grid;
  const CameraParameters* cams[2] = {&s.a, &s.b};
  const char* names[2] = {"a", "b"};
  for (int i = 0; i < 2; ++i) {
    CameraModel& c = rig.cameras[i];
    c.width = s.width;
    c.height = s.height;
    c.fov_y_deg = cams[i]->fov_deg;
    c.mount = camera_pose(*cams[i], p, names[i]);
  }
  return rig;
}

}  // namespace calfree::engine
