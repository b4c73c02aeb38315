#include <calfree/engine/trajectory.hpp>

#include <cmath>
#include <random>

namespace calfree::engine {

Trajectory::Trajectory(const Params& p)
    : kind_(p.text("trajectory")),
      speed_(p.number("speed_mm_s")),
      center_(p.vec3("center_mm")),
      radius_(p.number("radius_mm")),
      rng_(static_cast<std::uint64_t>(p.integer("seed"))) {
  if (kind_ == "line") {
    points_ = {p.vec3("from_mm"), p.vec3("to_mm")};
  } else if (kind_ == "waypoints") {
    const auto& w = p.numbers("waypoints_mm");
    if (w.size() < 6 || w.size() % 3 != 0)
      p.fail("waypoints_mm", "needs at least two points, three numbers (x, y, z) each");
    for (std::size_t i = 0; i < w.size(); i += 3) points_.emplace_back(w[i], w[i + 1], w[i + 2]);
  }
  walk_ = center_;
}

Vec3 Trajectory::at(double t, double dt) {
  const double s = speed_ * t;  // arc length travelled
  if (kind_ == "circle") {
    const double a = s / radius_;
    return center_ + Vec3(0, radius_ * std::cos(a), radius_ * std::sin(a));
  }
  if (kind_ == "random_walk") {
    // constant speed, heading drifting smoothly, kept within 2 radii of the centre
    std::normal_distribution<double> n(0.0, 1.0);
    heading_ += Vec3(0, n(rng_), n(rng_)) * std::sqrt(dt) * 2.0;
    if ((walk_ - center_).norm() > 2 * radius_) heading_ = (center_ - walk_);
    if (heading_.norm() < 1e-9) heading_ = Vec3(0, 1, 0);
    heading_.normalize();
    walk_ += heading_ * speed_ * dt;
    return walk_;
  }
  // line (back and forth) and waypoints (a closed loop)
  std::vector<Vec3> loop = points_;
  if (kind_ == "line") loop = {points_[0], points_[1]};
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
