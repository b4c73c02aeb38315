#include <calfree/vision/geometry.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace calfree::vision {

Pose look_at(const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 fwd = target - eye;
  if (fwd.norm() < 1e-9) throw std::invalid_argument("look_at: eye and target coincide");
  const Vec3 z = fwd.normalized();
  const Vec3 x_raw = z.cross(up);
  if (x_raw.norm() < 1e-9) throw std::invalid_argument("look_at: view direction parallel to up");
  const Vec3 x = x_raw.normalized();
  const Vec3 y = z.cross(x);  // image down
  Pose p = Pose::Identity();
  p.linear().col(0) = x;
  p.linear().col(1) = y;
  p.linear().col(2) = z;
  p.translation() = eye;
  return p;
}

bool SphereImage::inside(const CameraModel& camera, double margin_px) const {
  return min.x() >= margin_px && min.y() >= margin_px && max.x() <= camera.width - margin_px &&
         max.y() <= camera.height - margin_px;
}

SphereImage sphere_image(const CameraModel& camera, const Vec3& c, double r) {
  const double f = camera.focal_px();
  Eigen::Matrix3d k;
  k << f, 0, 0.5 * camera.width, 0, f, 0.5 * camera.height, 0, 0, 1;
  // The silhouette's dual conic is C C^T - r^2 I in normalised image coordinates (the tangent
  // cone of the sphere); K maps it to pixels. Its pole of the line at infinity is the ellipse's
  // centre and its vertical/horizontal tangents bound it.
  const Eigen::Matrix3d d =
      k * (c * c.transpose() - r * r * Eigen::Matrix3d::Identity()) * k.transpose();
  SphereImage s;
  s.centre = Vec2(d(0, 2) / d(2, 2), d(1, 2) / d(2, 2));
  const Vec3 kc = k * c;
  s.point = Vec2(kc.x() / kc.z(), kc.y() / kc.z());
  const double hu = std::sqrt(std::max(0.0, d(0, 2) * d(0, 2) - d(0, 0) * d(2, 2))) / d(2, 2);
  const double hv = std::sqrt(std::max(0.0, d(1, 2) * d(1, 2) - d(1, 1) * d(2, 2))) / d(2, 2);
  s.min = s.centre - Vec2(hu, hv);
  s.max = s.centre + Vec2(hu, hv);
  s.area_px = 0;
  if (r > 0) {
    const Eigen::Matrix3d q = d.inverse();  // point conic
    const double det2 = q(0, 0) * q(1, 1) - q(0, 1) * q(1, 0);
    if (det2 > 0) s.area_px = M_PI * std::abs(q.determinant()) / std::pow(det2, 1.5);
  }
  return s;
}

std::optional<SphereImage> project_sphere(const CameraModel& camera, const Pose& mount_in_world,
                                          const Vec3& centre_mm, double radius_mm, double near_mm) {
  const Vec3 c = (mount_in_world * camera.mount).inverse() * centre_mm;  // camera frame
  const double r = std::max(radius_mm, 0.0);
  if (c.z() - r < near_mm) return std::nullopt;
  return sphere_image(camera, c, r);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::optional<double> sphere_hit(const Vec3& o, const Vec3& d, const Vec3& c, double r) {
  const Vec3 oc = o - c;
  const double b = oc.dot(d);
  const double cc = oc.squaredNorm() - r * r;
  if (cc <= 0) return 0.0;  // inside
  const double disc = b * b - cc;
  if (disc < 0) return std::nullopt;
  const double t = -b - std::sqrt(disc);
  if (t < 0) return std::nullopt;  // sphere behind
  return t;
}

std::optional<double> box_hit(const Vec3& o, const Vec3& d, const Vec3& half) {
  double t0 = -kInf, t1 = kInf;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (std::abs(o[i]) > half[i]) return std::nullopt;
      continue;
    }
    double a = (-half[i] - o[i]) / d[i], b = (half[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return std::nullopt;
  }
  if (t1 < 0) return std::nullopt;
  return std::max(t0, 0.0);
}

// Cylinder of radius r around local z, z in [-h, h].
std::optional<double> cylinder_hit(const Vec3& o, const Vec3& d, double r, double h) {
  if (o.head<2>().squaredNorm() <= r * r && std::abs(o.z()) <= h) return 0.0;
  double best = kInf;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-15) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      for (double t : {(-b - sq) / a, (-b + sq) / a})
        if (t >= 0 && std::abs(o.z() + t * d.z()) <= h) best = std::min(best, t);
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    for (double zc : {-h, h}) {
      const double t = (zc - o.z()) / d.z();
      if (t >= 0 && (o + t * d).head<2>().squaredNorm() <= r * r) best = std::min(best, t);
    }
  }
  if (best == kInf) return std::nullopt;
  return best;
}

}  // namespace

namespace {
// ray_hit with the origin already in the shape's frame (`local`, unused for spheres)
std::optional<double> ray_hit_from(const VisualShape& shape, const Vec3& origin, const Vec3& local,
                                   const Vec3& dir) {
  if (shape.kind == VisualShape::Kind::Sphere)
    return sphere_hit(origin, dir, shape.pose.translation(), shape.size.x());
  const Vec3 d = shape.pose.linear().transpose() * dir;
  if (shape.kind == VisualShape::Kind::Box) return box_hit(local, d, 0.5 * shape.size);
  return cylinder_hit(local, d, shape.size.x(), 0.5 * shape.size.z());
}
}  // namespace

std::optional<double> ray_hit(const VisualShape& shape, const Vec3& origin, const Vec3& dir) {
  const Vec3 local =
      shape.kind == VisualShape::Kind::Sphere ? origin : Vec3(shape.pose.inverse() * origin);
  return ray_hit_from(shape, origin, local, dir);
}

bool segment_blocked(const std::vector<VisualShape>& shapes, std::size_t skip, const Vec3& origin,
                     const Vec3& point, double stop_short_mm) {
  const Vec3 seg = point - origin;
  const double len = seg.norm();
  if (len < 1e-9) return false;
  const Vec3 dir = seg / len;
  const double limit = len - stop_short_mm;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (i == skip) continue;
    const auto t = ray_hit(shapes[i], origin, dir);
    if (t && *t < limit) return true;
  }
  return false;
}

namespace {
double bounding_radius(const VisualShape& s) {
  switch (s.kind) {
    case VisualShape::Kind::Sphere:
      return s.size.x();
    case VisualShape::Kind::Box:
      return 0.5 * s.size.norm();
    case VisualShape::Kind::Cylinder:
      return std::hypot(std::max(s.size.x(), s.size.y()), 0.5 * s.size.z());
  }
  return s.size.norm();
}
}  // namespace

double visible_fraction(const std::vector<VisualShape>& shapes,
                        const std::vector<std::size_t>& ignore, const Vec3& eye, const Vec3& centre,
                        double radius, int rim_points, double rim, std::size_t* blocker) {
  if (blocker) *blocker = shapes.size();
  const Vec3 to_c = centre - eye;
  const double dist = to_c.norm();
  if (dist <= radius) return 0.0;  // the camera is inside the marker
  const Vec3 axis = to_c / dist;
  const double cone = std::asin(std::min(1.0, radius / dist));
  // candidates: shapes whose bounding sphere reaches into the marker's view cone, nearer than it
  std::vector<std::size_t> near;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (std::find(ignore.begin(), ignore.end(), i) != ignore.end()) continue;
    const Vec3 to_b = shapes[i].pose.translation() - eye;
    const double db = to_b.norm(), rb = bounding_radius(shapes[i]);
    if (db - rb >= dist) continue;  // nearest point beyond the centre: cannot hide the front
    if (db > rb) {
      const double ang = std::acos(std::clamp(to_b.dot(axis) / db, -1.0, 1.0));
      if (ang - std::asin(std::min(1.0, rb / db)) > cone) continue;
    }
    near.push_back(i);
  }
  if (near.empty()) return 1.0;
  // sample points: the centre and points on the silhouette's tangent circle, `rim` of the way out
  const Vec3 back = -axis;
  const Vec3 q = centre + back * (radius * radius / dist);
  const double rho = radius * std::sqrt(1.0 - radius * radius / (dist * dist));
  const Vec3 e1 = back.unitOrthogonal(), e2 = back.cross(e1);
  // every ray starts at the eye: its place in each candidate's own frame is the same for all
  std::vector<Vec3> eye_local(near.size());
  for (std::size_t k = 0; k < near.size(); ++k)
    if (shapes[near[k]].kind != VisualShape::Kind::Sphere)
      eye_local[k] = shapes[near[k]].pose.inverse() * eye;
  int clear = 0;
  const int n = rim_points + 1;
  std::vector<int> hid(blocker ? near.size() : 0, 0);  // sample rays each candidate hides first
  for (int k = 0; k < n; ++k) {
    const double ph = 2 * M_PI * k / rim_points;
    const Vec3 p =
        k == rim_points ? centre : Vec3(q + rim * rho * (std::cos(ph) * e1 + std::sin(ph) * e2));
    const Vec3 dir = (p - eye).normalized();
    const auto entry = sphere_hit(eye, dir, centre, radius);
    const double limit = entry ? *entry : (p - eye).norm();
    bool blocked = false;
    for (std::size_t k = 0; k < near.size() && !blocked; ++k) {
      const auto t = ray_hit_from(shapes[near[k]], eye, eye_local[k], dir);
      blocked = t && *t < limit;
      if (blocked && blocker) ++hid[k];
    }
    if (!blocked) ++clear;
  }
  if (blocker && clear < n)
    *blocker =
        near[static_cast<std::size_t>(std::max_element(hid.begin(), hid.end()) - hid.begin())];
  return static_cast<double>(clear) / n;
}

std::string out_of_image_why(const CameraModel& camera, const Vec2& min, const Vec2& max,
                             const Vec2& at, const char* where) {
  char text[200];
  std::snprintf(text, sizeof text, "out of the image, past the %s (%s (%.1f, %.1f) px)",
                camera.edges_crossed(min, max).c_str(), where, at.x(), at.y());
  return text;
}

std::string why_unseen(const CameraModel& camera, const Pose& mount_in_world,
                       const std::vector<VisualShape>& shapes, std::size_t self, const Vec3& centre,
                       double radius, double near_mm, double min_visible,
                       std::optional<SphereImage>* image) {
  char text[160];
  const auto img = project_sphere(camera, mount_in_world, centre, radius, near_mm);
  if (image) *image = img;
  const Pose cam = mount_in_world * camera.mount;
  if (!img) {
    const double z = (cam.inverse() * centre).z();
    if (z <= 0) return "behind the camera";
    std::snprintf(text, sizeof text, "too near the camera (%.0f mm ahead)", z);
    return text;
  }
  if (!camera.in_image(img->centre))
    return out_of_image_why(camera, img->min, img->max, img->centre);
  if (min_visible <= 0) return {};
  // the plain test first (projected's every observation); which shape hides it only if one does
  const double seen = visible_fraction(shapes, {self}, cam.translation(), centre, radius);
  if (seen >= min_visible) return {};
  std::size_t blocker = shapes.size();
  visible_fraction(shapes, {self}, cam.translation(), centre, radius, 8, 0.9, &blocker);
  // the hiding shape by its role: "the tool", "the tip marker", "the table"
  std::string by = blocker < shapes.size() ? shapes[blocker].role : std::string();
  std::replace(by.begin(), by.end(), '_', ' ');
  by = by.empty() ? "another shape" : "the " + by;
  std::snprintf(text, sizeof text, "hidden behind %s (%.0f %% of it in view)", by.c_str(),
                100 * seen);
  return text;
}

std::array<MarkerSphere, 2> scene_markers(const SimScene& scene,
                                          const std::vector<VisualShape>& shapes) {
  std::array<MarkerSphere, 2> m;
  m[0].index = m[1].index = shapes.size();
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (shapes[i].role == "tip_marker" && m[0].index == shapes.size()) m[0].index = i;
    if (shapes[i].role == "target" && m[1].index == shapes.size()) m[1].index = i;
  }
  m[0].centre = scene.tip_marker();
  m[0].radius = m[0].index < shapes.size() ? shapes[m[0].index].size.x() : 0.0;
  m[1].centre = scene.target();
  m[1].radius = scene.target_radius_mm();
  return m;
}

const VisualShape* find_role(const std::vector<VisualShape>& shapes, const char* role) {
  for (const auto& s : shapes)
    if (s.role == role) return &s;
  return nullptr;
}

}  // namespace calfree::vision
