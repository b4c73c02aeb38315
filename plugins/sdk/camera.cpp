#include <calfree/camera.hpp>

#include <cmath>
#include <cstdio>

namespace calfree {

// (snprintf, not "(" + std::to_string(...) + ...: GCC 12's -Wrestrict misfires on that inside
// std::string at -O3, which made Release builds fail under -Werror)
std::string key_text(const Key& k) {
  char text[64];
  std::snprintf(text, sizeof text, "(%d, %d, %d, %d)", k.ax, k.ay, k.bx, k.by);
  return text;
}

std::string CameraModel::edges_crossed(const Vec2& min, const Vec2& max) const {
  std::string out;
  auto add = [&](bool past, const char* edge) {
    if (past) out += (out.empty() ? "" : " and ") + std::string(edge);
  };
  add(min.x() < 0, "left");
  add(max.x() > width, "right");
  add(min.y() < 0, "top");
  add(max.y() > height, "bottom");
  if (out.empty()) return out;
  return out + (out.find(" and ") == std::string::npos ? " edge" : " edges");
}

double CameraModel::focal_px() const {
  return 0.5 * height / std::tan(0.5 * fov_y_deg * M_PI / 180.0);
}

std::optional<Vec2> CameraModel::project(const Pose& mount_in_world, const Vec3& world_mm) const {
  const Vec3 p = (mount_in_world * mount).inverse() * world_mm;  // camera frame
  if (p.z() <= 1.0) return std::nullopt;
  const double f = focal_px();
  return Vec2(0.5 * width + f * p.x() / p.z(), 0.5 * height + f * p.y() / p.z());
}

bool CameraModel::in_image(const Vec2& px, double margin_px) const {
  return px.x() >= margin_px && px.y() >= margin_px && px.x() <= width - margin_px &&
         px.y() <= height - margin_px;
}

Grid::Grid(const CameraRig& rig) : size_(rig.grid) {
  for (int i = 0; i < 2; ++i) {
    cell_w_[i] = static_cast<double>(rig.cameras[i].width) / size_.cols;
    cell_h_[i] = static_cast<double>(rig.cameras[i].height) / size_.rows;
  }
}

std::array<int, 2> Grid::cell(int cam, const Vec2& tip_px, const Vec2& target_px) const {
  const Vec2 d = target_px - tip_px;
  // y up: image v grows downwards, so a target above the tip has a positive y cell
  return {static_cast<int>(std::floor(d.x() / cell_w_[cam] + 0.5)),
          static_cast<int>(std::floor(-d.y() / cell_h_[cam] + 0.5))};
}

Key Grid::key(const Vec2& tip_a, const Vec2& target_a, const Vec2& tip_b,
              const Vec2& target_b) const {
  const auto a = cell(0, tip_a, target_a);
  const auto b = cell(1, tip_b, target_b);
  return Key{a[0], a[1], b[0], b[1]};
}

Key Grid::key(const Vec4& p) const {
  return key(Vec2::Zero(), Vec2(p[0], p[1]), Vec2::Zero(), Vec2(p[2], p[3]));
}

}  // namespace calfree
