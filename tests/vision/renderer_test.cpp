// The OSMesa renderer: image size and orientation, agreement with CameraModel, one context per
// renderer in several threads, a renderer moving between threads.
#include <gtest/gtest.h>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/geometry.hpp>
#include <calfree/vision/renderer.hpp>

#include "support.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <thread>

namespace calfree::vision {
namespace {

Vec3 pixel_rgb(const Image& img, int u, int v) {
  const std::uint8_t* p = &img.bgr[(static_cast<std::size_t>(v) * img.width + u) * 3];
  return Vec3(p[2], p[1], p[0]) / 255.0;
}

// A camera at the origin looking along +x (identity mount frame); shapes in front of it.
CameraModel forward_camera(int w = 320, int h = 240) {
  CameraModel cam;
  cam.width = w;
  cam.height = h;
  cam.mount = look_at({0, 0, 0}, {100, 0, 0});
  return cam;
}

TEST(Renderer, SizeAndBackground) {
  SceneRenderer dut;
  Image img;
  dut.render({}, forward_camera(200, 100), Pose::Identity(), img);
  ASSERT_EQ(img.width, 200);
  ASSERT_EQ(img.height, 100);
  ASSERT_EQ(img.bgr.size(), 200u * 100 * 3);
  EXPECT_TRUE(pixel_rgb(img, 7, 93).isApprox(Vec3(0.12, 0.12, 0.15), 0.02));
}

// Top row first, left is left: a red ball above the optical axis and a white one to its right
// land in the top half and the right half of the image, where CameraModel::project puts them.
TEST(Renderer, ImagesAreTheRightWayUp) {
  SceneRenderer dut;
  const CameraModel cam = forward_camera();
  const Vec3 up(500, 0, 120), right(500, -150, 0);  // world z up; -y is to the camera's right
  std::vector<VisualShape> shapes{test::sphere(up, 20, {0.9f, 0.05f, 0.05f}),
                                  test::sphere(right, 20, {1, 1, 1})};
  Image img;
  dut.render(shapes, cam, Pose::Identity(), img);
  const Vec2 pu = *cam.project(Pose::Identity(), up), pr = *cam.project(Pose::Identity(), right);
  EXPECT_LT(pu.y(), 120);
  EXPECT_GT(pr.x(), 160);
  const Vec3 red = pixel_rgb(img, int(pu.x()), int(pu.y()));
  EXPECT_GT(red.x(), 0.5);
  EXPECT_LT(red.y(), 0.1);
  EXPECT_GT(pixel_rgb(img, int(pr.x()), int(pr.y())).minCoeff(), 0.8);
  // and the mirror positions hold background
  EXPECT_LT(pixel_rgb(img, int(pu.x()), 240 - int(pu.y())).x(), 0.2);
  EXPECT_LT(pixel_rgb(img, 320 - int(pr.x()), int(pr.y())).x(), 0.2);
}

// Every kind of shape, seen from a camera looking down on it; boxes and cylinders in their pose.
TEST(Renderer, ShapesAreWhereTheirPoseSays) {
  SceneRenderer dut;
  CameraModel cam;
  cam.mount = look_at({0, 0, 1000}, {0, 0, 0}, Vec3::UnitX());  // above, image up = +x
  auto box = test::box({0, 150, 0}, {40, 40, 40}, {0.2f, 0.9f, 0.2f});
  VisualShape cyl;
  cyl.kind = VisualShape::Kind::Cylinder;
  cyl.size = Vec3(15, 15, 200);  // along local z, turned to lie along world y
  cyl.pose = Pose(Eigen::Translation3d(0, -150, 0) * Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()));
  cyl.rgb = {0.2f, 0.2f, 0.9f};
  Image img;
  dut.render({box, cyl}, cam, Pose::Identity(), img);
  const Vec2 pb = *cam.project(Pose::Identity(), {0, 150, 20});
  EXPECT_GT(pixel_rgb(img, int(pb.x()), int(pb.y())).y(), 0.5);  // green box
  for (double y : {-60.0, -150.0, -240.0}) {                     // along the whole cylinder
    const Vec2 pc = *cam.project(Pose::Identity(), {0, y, 15});
    EXPECT_GT(pixel_rgb(img, int(pc.x()), int(pc.y())).z(), 0.5) << y;  // blue
  }
  const Vec2 off = *cam.project(Pose::Identity(), {60, -150, 0});
  EXPECT_LT(pixel_rgb(img, int(off.x()), int(off.y())).z(), 0.3);  // beside it: background
}

TEST(Renderer, NearerShapesHideFartherOnes) {
  SceneRenderer dut;
  const CameraModel cam = forward_camera();
  std::vector<VisualShape> shapes{test::sphere({600, 0, 0}, 40, {0.9f, 0.05f, 0.05f}),
                                  test::box({300, 0, 0}, {10, 20, 20}, {0.2f, 0.9f, 0.2f})};
  Image img;
  dut.render(shapes, cam, Pose::Identity(), img);
  const Vec3 centre = pixel_rgb(img, 160, 120);
  EXPECT_GT(centre.y(), 0.5);  // the green box in front, though drawn last... and first:
  std::swap(shapes[0], shapes[1]);
  dut.render(shapes, cam, Pose::Identity(), img);
  EXPECT_GT(pixel_rgb(img, 160, 120).y(), 0.5);
}

// Two cameras of different sizes through one renderer, and renderers in two threads at once,
// give the same pictures as one renderer in one thread.
TEST(Renderer, ContextsPerRendererAndThreads) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  CameraRig rig = test::standard_rig();
  rig.cameras[1].width = 160;
  rig.cameras[1].height = 120;
  SceneRenderer one;
  std::array<Image, 2> ref;
  for (int c = 0; c < 2; ++c) one.render(robot, rig.cameras[c], ref[c]);
  EXPECT_EQ(ref[1].width, 160);

  std::array<std::array<Image, 2>, 2> got;
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t)
    threads.emplace_back([&, t] {
      SceneRenderer mine;
      for (int rep = 0; rep < 20; ++rep)
        for (int c = 0; c < 2; ++c) mine.render(robot, rig.cameras[c], got[t][c]);
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 2; ++t)
    for (int c = 0; c < 2; ++c) EXPECT_EQ(got[t][c].bgr, ref[c].bgr) << t << c;

  // the first renderer, now used from another thread
  Image moved;
  std::thread([&] { one.render(robot, rig.cameras[0], moved); }).join();
  EXPECT_EQ(moved.bgr, ref[0].bgr);
}

// What render.markers_only rests on: every pixel a shape covers lies in its screen_box(), and
// every colour it shows is one of lit_bgr(its colour); and a frame drawn only in some boxes has
// the whole frame's pixels there and the background elsewhere. Spheres, boxes and cylinders of
// random sizes, colours and poses, some reaching past the image's edges.
TEST(Renderer, ScreenBoxesAndLitColoursHoldEveryPixelOfAShape) {
  Rng rng(episode_seed(2026, 1));
  std::uniform_real_distribution<double> u(-1, 1), v(0, 1);
  const CameraModel cam = forward_camera();
  SceneRenderer dut;
  const auto bg = dut.options().background;
  const std::array<std::uint8_t, 3> background{
      static_cast<std::uint8_t>(std::lround(255 * bg.z())),
      static_cast<std::uint8_t>(std::lround(255 * bg.y())),
      static_cast<std::uint8_t>(std::lround(255 * bg.x()))};
  int drawn = 0;
  for (int i = 0; i < 60; ++i) {
    VisualShape s;
    s.kind = static_cast<VisualShape::Kind>(i % 3);
    s.size = Vec3(5 + 40 * v(rng), 5 + 40 * v(rng), 5 + 80 * v(rng));
    if (s.kind == VisualShape::Kind::Sphere) s.size = Vec3::Constant(s.size.x());
    s.pose = Pose(Eigen::Translation3d(150 + 250 * v(rng), 150 * u(rng), 110 * u(rng)) *
                  Eigen::AngleAxisd(M_PI * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized()));
    s.rgb = Eigen::Vector3f(static_cast<float>(v(rng)), static_cast<float>(v(rng)),
                            static_cast<float>(v(rng)));
    const std::vector<VisualShape> shapes{s};
    std::vector<std::uint8_t> frame;
    dut.render_bgra(shapes, cam, Pose::Identity(), frame);
    const auto box = dut.screen_box(s, cam, Pose::Identity());
    const auto lit = dut.lit_bgr(s.rgb);
    int covered = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const std::uint8_t* p = &frame[(static_cast<std::size_t>(y) * cam.width + x) * 4];
        const std::array<std::uint8_t, 3> bgr{p[0], p[1], p[2]};
        if (bgr == background) continue;
        ++covered;
        ASSERT_TRUE(box && x >= box->x0 && x < box->x1 && y >= box->y0 && y < box->y1)
            << "shape " << i << ": pixel (" << x << ", " << y << ") outside its box";
        ASSERT_TRUE(std::binary_search(lit.begin(), lit.end(), bgr))
            << "shape " << i << ": colour (" << int(p[0]) << ", " << int(p[1]) << ", " << int(p[2])
            << ") not among its lit shades";
      }
    if (covered == 0) continue;
    ++drawn;
    // drawn in its box alone: the same pixels in the box, background outside
    // (the frame drawn in the other half of the box first: clearing those pixels is the next
    // frame's part)
    BoxedFrame boxed;
    const int mid = (box->x0 + box->x1) / 2;
    dut.render_bgra(shapes, cam, Pose::Identity(), boxed, {{mid, box->y0, box->x1, box->y1}});
    const std::vector<PixelBox> only{{box->x0, box->y0, mid, box->y1}};
    dut.render_bgra(shapes, cam, Pose::Identity(), boxed, only);
    const std::vector<std::uint8_t>& part = boxed.bgra;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const std::size_t k = (static_cast<std::size_t>(y) * cam.width + x) * 4;
        const bool inside = x >= only[0].x0 && x < only[0].x1 && y >= only[0].y0 && y < only[0].y1;
        const std::array<std::uint8_t, 3> want =
            inside ? std::array<std::uint8_t, 3>{frame[k], frame[k + 1], frame[k + 2]} : background;
        ASSERT_EQ((std::array<std::uint8_t, 3>{part[k], part[k + 1], part[k + 2]}), want)
            << "shape " << i << ", pixel (" << x << ", " << y << ")";
      }
  }
  EXPECT_GT(drawn, 40);
}

}  // namespace
}  // namespace calfree::vision
