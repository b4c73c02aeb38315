#include <calfree/engine/trajectory.hpp>

#include <cmath>
#include <random>

namespace calfree::engine {

Trajectory::Trajectory(const TrajectoryParameters& path)
    : p_(path), rng_(path.seed), walk_(path.center_mm) {
  if (p_.trajectory == "line") {
    points_ = {p_.from_mm, p_.to_mm};
  } else if (p_.trajectory == "waypoints") {
    const auto& w = p_.waypoints_mm;
    for (std::size_t i = 0; i + 2 < w.size(); i += 3)
      points_.emplace_back(w[i], w[i + 1], w[i + 2]);
  }
}

Vec3 Trajectory::at(double t, double dt) {
  const double s = p_.speed_mm_s * t;  // arc length travelled
  if (p_.trajectory == "circle") {
    const double a = s / p_.radius_mm;
    return p_.center_mm + Vec3(0, p_.radius_mm * std::cos(a), p_.radius_mm * std::sin(a));
  }
  if (p_.trajectory == "random_walk") {
    // constant speed, heading drifting smoothly, kept within 2 radii of the centre
    std::normal_distribution<double> n(0.0, 1.0);
    heading_ += Vec3(0, n(rng_), n(rng_)) * std::sqrt(dt) * 2.0;
    if ((walk_ - p_.center_mm).norm() > 2 * p_.radius_mm) heading_ = (p_.center_mm - walk_);
    if (heading_.norm() < 1e-9) heading_ = Vec3(0, 1, 0);
    heading_.normalize();
    walk_ += heading_ * p_.speed_mm_s * dt;
    return walk_;
  }
  // line (back and forth) and waypoints (a closed loop)
  std::vector<Vec3> loop = points_;
  if (p_.trajectory == "line") loop = {points_[0], points_[1]};
  double total = 0;
  for (std::size_t i = 0; i < loop.size(); ++i)
    total += (loop[(i + 1) % loop.size()] - loop[i]).norm();
  if (total <= 0) return loop[0];
  double d = std::fmod(s, total);
  for (std::size_t i = 0;; i = (i + 1) % loop.size()) {
    const Vec3 a = loop[i], b = loop[(i + 1) % loop.size()];
    const double len = (b - a).norm();
    if (d <= len || len <= 0) return len <= 0 ? a : Vec3(a + (b - a) * (d / len));
    d -= len;
  }
}

}  // namespace calfree::engine
