// Camera geometry shared by the vision backends and their tests: camera poses from a look-at
// point, the exact image of a sphere (its silhouette ellipse), and ray casts against the
// scene's visual shapes (for occlusion).
//
// Image coordinates as in CameraModel::project: continuous pixels, u right, v down, pixel (i, j)
// covers [i, i+1) x [j, j+1), principal point at (width/2, height/2).
#pragma once

#include <calfree/camera.hpp>
#include <calfree/scene.hpp>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace calfree::vision {

// Camera frame (x right, y down, z forward) at `eye` looking at `target`, with image "up" as
// close to `up` as possible. Throws std::invalid_argument when eye == target or the view
// direction is parallel to `up`.
Pose look_at(const Vec3& eye, const Vec3& target, const Vec3& up = Vec3::UnitZ());

// The image of a sphere: an ellipse (the silhouette of the tangent cone from the camera).
struct SphereImage {
  Vec2 centre;     // centre of the silhouette ellipse, px: what a blob detector measures
  Vec2 point;      // projection of the sphere's centre, px (differs off-axis by up to pixels)
  Vec2 min, max;   // bounding box of the silhouette, px
  double area_px;  // area of the silhouette ellipse, px^2
  // The whole silhouette lies inside the image, `margin_px` from every border.
  bool inside(const CameraModel& camera, double margin_px = 0) const;
};

// Image of the sphere of centre `c` (camera frame, any unit) and radius `r` (the same unit), wholly
// in front of the camera (c.z() > r).
SphereImage sphere_image(const CameraModel& camera, const Vec3& c, double r);
// Image of the sphere (centre `centre_mm`, radius `radius_mm`, world) in `camera` whose mount
// frame is at `mount_in_world`. nullopt unless the whole sphere lies in front of the camera
// (at least `near_mm` ahead of it); radius 0 gives a point.
std::optional<SphereImage> project_sphere(const CameraModel& camera, const Pose& mount_in_world,
                                          const Vec3& centre_mm, double radius_mm,
                                          double near_mm = 1.0);

// Distance along the ray origin + t * dir (dir a unit vector) to the first point where it enters
// `shape`, t > 0; nullopt when it misses. A ray starting inside a shape hits it at t = 0+.
std::optional<double> ray_hit(const VisualShape& shape, const Vec3& origin, const Vec3& dir);

// True when any shape but shapes[skip] crosses the segment from `origin` to `point` before the
// last `stop_short_mm` of it (the marker's own radius, so the marker does not hide itself).
bool segment_blocked(const std::vector<VisualShape>& shapes, std::size_t skip, const Vec3& origin,
                     const Vec3& point, double stop_short_mm);

// Fraction (0..1) of a sphere marker that the camera at `eye` sees past the other shapes: the
// share of sample rays (to its centre and to `rim_points` points `rim` of the way out to its
// silhouette) that reach the sphere before any shape not listed in `ignore` (list the marker's
// own index there). Shapes whose bounding sphere lies outside the marker's view cone are skipped
// without casting rays, so the test is cheap in a scene with many shapes. `blocker`, when given,
// gets the index of the shape that hides the most sample rays (shapes.size() when none does).
double visible_fraction(const std::vector<VisualShape>& shapes,
                        const std::vector<std::size_t>& ignore, const Vec3& eye, const Vec3& centre,
                        double radius, int rim_points = 8, double rim = 0.9,
                        std::size_t* blocker = nullptr);

// "out of the image, past the <edges> (<where> (u, v) px)": a marker whose image box [min, max]
// reaches past the image, `at` the point named by `where`. One text for why_unseen and the
// detector, as lost_why counts reasons by the part before " (".
std::string out_of_image_why(const CameraModel& camera, const Vec2& min, const Vec2& max,
                             const Vec2& at, const char* where = "at");

// Why camera `camera` (its mount frame at `mount_in_world`) does not see the sphere marker
// shapes[self] (centre, radius; self may be shapes.size() for a marker not among them), from the
// scene's geometry alone, as MarkerSighting::why; empty when it sees it. Checked in this order:
//   "behind the camera" (its centre) / "too near the camera (N mm ahead)" (not wholly near_mm
//     ahead),
//   "out of the image, past the left edge (at (u, v) px)": its silhouette's centre not inside
//     the image (the detector's sphere fit keeps a ball the border cuts while its centre is in);
//     the edges its silhouette crosses and where its centre is,
//   "hidden behind the tool (N % of it in view)": less than min_visible of it unhidden
//     (visible_fraction); the shape hiding the most of it, by role. min_visible 0: not checked.
// `image` gets the marker's image when it is wholly in front.
// What a simulated camera takes for seeing a marker, unless configured otherwise: wholly this far
// ahead of it, and at least this share of it unhidden (`projected`'s near_mm and min_visible
// defaults; `rendered` explains its misses by the same). 0.3: the detector still finds a tip
// marker with about a third of it in view (Agreement.TheySeeTheSameWhereTheTipMeetsTheBall).
inline constexpr double kDefaultNearMm = 5, kDefaultMinVisible = 0.3;
std::string why_unseen(const CameraModel& camera, const Pose& mount_in_world,
                       const std::vector<VisualShape>& shapes, std::size_t self, const Vec3& centre,
                       double radius, double near_mm, double min_visible,
                       std::optional<SphereImage>* image = nullptr);

// A marker of a simulated scene as a sphere: its centre (the scene's own), radius, and index
// among the shapes it was found in (their size when it is not among them).
struct MarkerSphere {
  Vec3 centre = Vec3::Zero();
  double radius = 0;
  std::size_t index = 0;
};
// The tip marker and the target of `scene`, in that order, indexed among `shapes` (the scene's
// shapes(): the first of role "tip_marker" / "target"; the tip's radius from its shape).
std::array<MarkerSphere, 2> scene_markers(const SimScene& scene,
                                          const std::vector<VisualShape>& shapes);

// The first shape with role `role`, or nullptr.
const VisualShape* find_role(const std::vector<VisualShape>& shapes, const char* role);

}  // namespace calfree::vision
