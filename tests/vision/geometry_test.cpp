// Camera geometry: look_at, the silhouette of a sphere, ray casts and visible fractions.
#include <gtest/gtest.h>
#include <calfree/vision/geometry.hpp>

#include "support.hpp"

#include <cmath>

namespace calfree::vision {
namespace {

TEST(LookAt, AxesAreRightDownForward) {
  const Pose p = look_at({0, 0, 0}, {100, 0, 0});
  EXPECT_TRUE(p.linear().col(2).isApprox(Vec3::UnitX()));   // forward
  EXPECT_TRUE(p.linear().col(0).isApprox(-Vec3::UnitY()));  // right of +x, z up, is -y
  EXPECT_TRUE(p.linear().col(1).isApprox(-Vec3::UnitZ()));  // image down is world down
  EXPECT_NEAR(p.linear().determinant(), 1.0, 1e-12);
  EXPECT_THROW(look_at({1, 2, 3}, {1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(look_at({0, 0, 0}, {0, 0, 10}), std::invalid_argument);
}

TEST(ProjectSphere, PointMatchesCameraModel) {
  CameraModel cam;
  cam.mount = look_at({-200, 100, 80}, {200, 0, 0});
  const Pose mount(Eigen::Translation3d(450, 0, 600));
  const Vec3 p(700, 40, 630);
  const auto s = project_sphere(cam, mount, p, 0.0);
  const auto q = cam.project(mount, p);
  ASSERT_TRUE(s && q);
  EXPECT_NEAR((s->centre - *q).norm(), 0, 1e-9);
  EXPECT_NEAR((s->point - *q).norm(), 0, 1e-9);
  EXPECT_EQ(s->area_px, 0);
}

TEST(ProjectSphere, OnAxisSphereIsACentredCircle) {
  CameraModel cam;  // identity mount: camera looks along +z of the mount frame
  const auto s = project_sphere(cam, Pose::Identity(), {0, 0, 500}, 20);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->centre.x(), 160, 1e-9);
  EXPECT_NEAR(s->centre.y(), 120, 1e-9);
  // radius f tan(asin(r / d))
  const double rp = cam.focal_px() * std::tan(std::asin(20.0 / 500));
  EXPECT_NEAR(s->max.x() - s->centre.x(), rp, 1e-9);
  EXPECT_NEAR(s->centre.y() - s->min.y(), rp, 1e-9);
  EXPECT_NEAR(s->area_px, M_PI * rp * rp, 1e-6);
}

// Off axis the silhouette's centre moves outwards from the projected centre; check it against
// the silhouette traced point by point (the tangent circle of the sphere, projected).
TEST(ProjectSphere, OffAxisCentreMatchesTracedSilhouette) {
  CameraModel cam;
  const Vec3 c(150, 90, 300);
  const double r = 30;
  const auto s = project_sphere(cam, Pose::Identity(), c, r);
  ASSERT_TRUE(s);
  const double d = c.norm();
  const Vec3 u = -c / d, q = c + u * (r * r / d);
  const double rho = r * std::sqrt(1 - r * r / (d * d));
  const Vec3 e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  Vec2 lo(1e9, 1e9), hi(-1e9, -1e9);
  for (int k = 0; k < 3600; ++k) {
    const Vec3 p = q + rho * (std::cos(k * M_PI / 1800) * e1 + std::sin(k * M_PI / 1800) * e2);
    const Vec2 px = *cam.project(Pose::Identity(), p);
    lo = lo.cwiseMin(px);
    hi = hi.cwiseMax(px);
  }
  EXPECT_NEAR((s->min - lo).norm(), 0, 0.01);
  EXPECT_NEAR((s->max - hi).norm(), 0, 0.01);
  // an ellipse is symmetric about its centre, so its bounding box is centred on it
  EXPECT_NEAR((s->centre - 0.5 * (lo + hi)).norm(), 0, 0.01);
  EXPECT_GT((s->centre - s->point).norm(), 1.0) << "off-axis shift is real";
}

TEST(ProjectSphere, BehindOrStraddlingTheCameraIsNothing) {
  CameraModel cam;
  EXPECT_FALSE(project_sphere(cam, Pose::Identity(), {0, 0, -100}, 10));
  EXPECT_FALSE(project_sphere(cam, Pose::Identity(), {0, 0, 5}, 10));
  EXPECT_TRUE(project_sphere(cam, Pose::Identity(), {0, 0, 12}, 10));
}

TEST(RayHit, EachShapeKind) {
  const Vec3 o(0, 0, 0), x = Vec3::UnitX();
  const auto sphere = test::sphere({100, 0, 0}, 10, {1, 1, 1});
  EXPECT_NEAR(*ray_hit(sphere, o, x), 90, 1e-9);
  EXPECT_FALSE(ray_hit(sphere, o, -x));
  EXPECT_FALSE(ray_hit(sphere, o, Vec3(1, 1, 0).normalized()));
  auto box = test::box({100, 0, 0}, {20, 40, 40}, {1, 1, 1});
  EXPECT_NEAR(*ray_hit(box, o, x), 90, 1e-9);
  box.pose.linear() = Eigen::AngleAxisd(M_PI / 4, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(*ray_hit(box, o, x), 100 - 10 * std::sqrt(2.0), 1e-9);  // a corner first
  VisualShape cyl;
  cyl.kind = VisualShape::Kind::Cylinder;
  cyl.size = Vec3(5, 5, 100);  // along local z
  cyl.pose = Pose(Eigen::Translation3d(100, 0, 0));
  EXPECT_NEAR(*ray_hit(cyl, o, x), 95, 1e-9);                            // through the side
  EXPECT_NEAR(*ray_hit(cyl, {100, 0, -200}, Vec3::UnitZ()), 150, 1e-9);  // into a cap
  EXPECT_FALSE(ray_hit(cyl, {100, 0, 60}, x));                           // beyond its end
  EXPECT_NEAR(*ray_hit(cyl, {100, 0, 0}, x), 0, 1e-12);                  // from inside
}

TEST(VisibleFraction, CountsHiddenSamples) {
  const Vec3 eye(0, 0, 0), c(300, 0, 0);
  std::vector<VisualShape> shapes{test::sphere(c, 20, {1, 0, 0})};
  EXPECT_EQ(visible_fraction(shapes, {0}, eye, c, 20), 1.0);
  // a wall in front of the whole ball
  shapes.push_back(test::box({150, 0, 0}, {2, 100, 100}, {0.5f, 0.5f, 0.5f}));
  EXPECT_EQ(visible_fraction(shapes, {0}, eye, c, 20), 0.0);
  EXPECT_EQ(visible_fraction(shapes, {0, 1}, eye, c, 20), 1.0);
  // a thin bar across its upper half (z > 0) hides the centre-line samples above
  shapes[1] = test::box({150, 0, 7.5}, {2, 100, 10}, {0.5f, 0.5f, 0.5f});
  const double f = visible_fraction(shapes, {0}, eye, c, 20);
  EXPECT_GT(f, 0.2);
  EXPECT_LT(f, 1.0);
  // behind the ball: hides nothing
  shapes[1] = test::box({400, 0, 0}, {2, 100, 100}, {0.5f, 0.5f, 0.5f});
  EXPECT_EQ(visible_fraction(shapes, {0}, eye, c, 20), 1.0);
}

}  // namespace
}  // namespace calfree::vision
