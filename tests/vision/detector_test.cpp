// The marker detector on synthetic images (known sub-pixel discs) and on rendered images (known
// geometry): positions, absent markers, a second red blob, noise, partial occlusion, borders.
#include <gtest/gtest.h>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/geometry.hpp>
#include <calfree/vision/renderer.hpp>

#include <opencv2/imgproc.hpp>

#include "support.hpp"

#include <array>
#include <cmath>
#include <random>

namespace calfree::vision {
namespace {

const cv::Scalar kBackground(38, 30, 30), kRed(13, 13, 230), kWhite(250, 250, 250),
    kGrey(120, 110, 110);

cv::Mat canvas() { return cv::Mat(240, 320, CV_8UC3, kBackground); }

// A filled disc centred at continuous pixel coordinates `c` (pixel (i, j) centred at
// (i + 0.5, j + 0.5)), drawn with 8 fractional bits.
void disc(cv::Mat& m, const Vec2& c, double r, const cv::Scalar& colour) {
  const double s = 256;
  cv::circle(m, cv::Point(cvRound((c.x() - 0.5) * s), cvRound((c.y() - 0.5) * s)), cvRound(r * s),
             colour, cv::FILLED, cv::LINE_8, 8);
}

TEST(Detector, FindsSubPixelPositions) {
  MarkerDetector dut;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 50; ++i) {
    cv::Mat m = canvas();
    const Vec2 tip(60 + 200 * u(rng), 40 + 160 * u(rng));
    const Vec2 target(tip.x() > 160 ? 40 + 60 * u(rng) : 220 + 60 * u(rng), 30 + 180 * u(rng));
    const double rt = 5 + 6 * u(rng), rg = 6 + 12 * u(rng);
    disc(m, tip, rt, kWhite);
    disc(m, target, rg, kRed);
    const CameraView v = dut.detect(m);  // no camera: centroids
    ASSERT_TRUE(v.tip.visible && v.target.visible) << i;
    EXPECT_LT((v.tip.px - tip).norm(), 0.25) << i;
    EXPECT_LT((v.target.px - target).norm(), 0.25) << i;
    EXPECT_NEAR(v.target.area_px, M_PI * rg * rg, 0.15 * M_PI * rg * rg) << i;
  }
}

TEST(Detector, AbsentTargetIsNotVisible) {
  MarkerDetector dut;
  cv::Mat m = canvas();
  disc(m, {100, 100}, 8, kWhite);
  disc(m, {200, 100}, 12, kGrey);  // grey is not red, and not white
  const CameraView v = dut.detect(m);
  EXPECT_TRUE(v.tip.visible);
  EXPECT_FALSE(v.target.visible);
  EXPECT_FALSE(dut.detect(canvas()).tip.visible);
  // a blob below min_area_px is nothing, not a guess
  cv::Mat speck = canvas();
  cv::rectangle(speck, cv::Rect(50, 50, 3, 3), kRed, cv::FILLED);
  EXPECT_FALSE(dut.detect(speck).target.visible);
}

TEST(Detector, SecondSmallerRedBlobDoesNotMoveTheTarget) {
  MarkerDetector dut;
  cv::Mat m = canvas();
  const Vec2 target(210.3, 140.7);
  disc(m, target, 14, kRed);
  disc(m, {80.5, 60.5}, 9, kRed);  // a smaller red thing elsewhere
  disc(m, {120.2, 180.9}, 7, kWhite);
  const CameraView v = dut.detect(m);
  ASSERT_TRUE(v.target.visible);
  EXPECT_LT((v.target.px - target).norm(), 0.25);
}

// Touching in the image, the two red blobs merge into one; the sphere fit still keeps to the
// larger ball's outline.
TEST(Detector, TouchingSmallerRedBlobDoesNotMoveTheTarget) {
  CameraModel cam;
  cv::Mat m = canvas();
  const Vec2 target(180.4, 120.3);
  disc(m, target, 12, kRed);
  disc(m, target + Vec2(-16.5, 2), 5, kRed);
  MarkerDetector dut;
  const CameraView v = dut.detect(m, &cam);
  ASSERT_TRUE(v.target.visible);
  EXPECT_LT((v.target.px - target).norm(), 0.4);
}

TEST(Detector, NoiseDoesNotFoolIt) {
  MarkerDetector dut;
  cv::Mat m = canvas();
  const Vec2 tip(150.4, 100.2), target(240.8, 150.3);
  disc(m, tip, 9, kWhite);
  disc(m, target, 13, kRed);
  // Gaussian sensor noise, sigma 12 grey levels, and salt-and-pepper specks in red and white
  cv::Mat noise(m.size(), CV_16SC3);
  cv::theRNG().state = 42;
  cv::randn(noise, 0, 12);
  cv::Mat noisy;
  m.convertTo(noisy, CV_16SC3);
  noisy += noise;
  noisy.convertTo(m, CV_8UC3);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> ux(0, 319), uy(0, 239);
  for (int i = 0; i < 300; ++i)
    m.at<cv::Vec3b>(uy(rng), ux(rng)) = i % 2 ? cv::Vec3b(13, 13, 230) : cv::Vec3b(255, 255, 255);
  const CameraView v = dut.detect(m);
  ASSERT_TRUE(v.tip.visible && v.target.visible);
  EXPECT_LT((v.tip.px - tip).norm(), 0.5);
  EXPECT_LT((v.target.px - target).norm(), 0.5);
}

TEST(Detector, BlobTouchingTheBorderIsNotVisible) {
  MarkerDetector dut;
  cv::Mat m = canvas();
  disc(m, {5, 120}, 12, kRed);  // cut off by the left border
  EXPECT_FALSE(dut.detect(m).target.visible);
  DetectorConfig keep;
  keep.reject_border = false;
  MarkerDetector lenient(keep);
  EXPECT_TRUE(lenient.detect(m).target.visible);
}

// With the sphere fit, a rendered ball cut by the image border is still found where its
// silhouette's centre is (the fit leaves the border out of the outline): narrow cameras lost the
// ball a third of the time when it slipped part-way past an edge (tests/rigs/narrow_fov.yaml:
// 40 -> 18 mm tracking error). Without a camera (the centroid) it is not visible; a ball whose
// centre has left the image is not visible either.
TEST(Detector, SphereFitKeepsABallCutByTheBorderWhoseCentreIsInTheImage) {
  const CameraRig rig = test::standard_rig();
  const CameraModel& cam = rig.cameras[0];
  SceneRenderer renderer;
  MarkerDetector dut;
  Image img;
  int cut = 0, gone = 0;
  for (double y = -100; y <= 400; y += 5) {
    for (double z : {300.0, 600.0, 900.0}) {
      test::SceneRobot robot({450, 0, 600}, {700, y, z});
      const auto want =
          project_sphere(cam, robot.mount_pose(), robot.target(), robot.target_radius);
      if (!want || want->inside(cam)) continue;  // only balls the border cuts
      renderer.render(robot, cam, img);
      const MarkerSighting s = dut.detect(img, &cam).target;
      if (cam.in_image(want->centre, 2.0) && want->area_px > 100) {
        SCOPED_TRACE("target at y " + std::to_string(y) + ", z " + std::to_string(z));
        ASSERT_TRUE(s.visible);
        EXPECT_LT((s.px - want->centre).norm(), 1.0);
        // the silhouette's equivalent radius, as projected reports it (off the optical axis the
        // fitted cone's on-axis f tan a was up to a quarter smaller)
        const double r = std::sqrt(want->area_px / M_PI);
        EXPECT_NEAR(s.radius_px, r, 0.04 * r + 0.25);
        EXPECT_FALSE(MarkerDetector().detect(img).target.visible);  // no camera: centroid
        ++cut;
      } else if (!cam.in_image(want->centre, -2.0)) {
        EXPECT_FALSE(s.visible) << "centre " << want->centre.transpose();
        ++gone;
      }
    }
  }
  EXPECT_GE(cut, 3);  // the sweep met balls cut by the border, and balls gone past it
  EXPECT_GE(gone, 3);
}

// A ball whose centre is past the bottom edge, its part near the border hidden behind the tool
// (a grey bar): the red left does not touch the border, but its sphere fit's centre lies outside
// the image. That is a ball out of the image (as the projected cameras say), never a sighting
// outside it, which the SDK refuses (tracking on tests/rigs/near.yaml met one, and lost the view
// as a vision plugin fault).
TEST(Detector, ABallWhoseFittedCentreIsPastTheEdgeIsOutOfTheImage) {
  CameraModel cam;  // 320 x 240, the world in the camera's frame (x right, y down, z ahead)
  const double f = cam.focal_px(), cx = 0.5 * cam.width, cy = 0.5 * cam.height;
  // the exact silhouette of the ball (r 25 mm, 120 mm ahead, its image centre about 3 px past
  // the bottom edge), ray-cast per pixel
  const Vec3 ball(0, 71, 120);
  const double radius = 25;
  cv::Mat m = canvas();
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Vec3 d = Vec3((u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1).normalized();
      if ((ball - ball.dot(d) * d).squaredNorm() <= radius * radius)
        m.at<cv::Vec3b>(v, u) = cv::Vec3b(13, 13, 230);  // kRed
    }
  cv::rectangle(m, cv::Point(0, cam.height - 6), cv::Point(cam.width - 1, cam.height - 1), kGrey,
                cv::FILLED);
  cv::Mat red;
  cv::inRange(m, kRed, kRed, red);
  ASSERT_GT(cv::countNonZero(red), 500) << "most of the ball's image is in view";
  const MarkerSighting fit = MarkerDetector().detect(m, &cam).target;
  EXPECT_FALSE(fit.visible) << "at " << fit.px.transpose();
  EXPECT_NE(fit.why.find("out of the image, past the bottom edge"), std::string::npos) << fit.why;
  // without a camera (no sphere fit) the centroid of what is in view: a sighting in the image
  const MarkerSighting centroid = MarkerDetector().detect(m).target;
  ASSERT_TRUE(centroid.visible);
  EXPECT_TRUE(cam.in_image(centroid.px, 0.0));
}

TEST(Detector, HueBandWrapsAndCanBeMoved) {
  cv::Mat m = canvas();
  disc(m, {100, 100}, 10, cv::Scalar(60, 40, 220));  // red leaning to magenta: hue ~ 354 deg
  disc(m, {200, 100}, 10, cv::Scalar(40, 200, 40));  // green
  MarkerDetector red;
  EXPECT_LT((red.detect(m).target.px - Vec2(100, 100)).norm(), 0.3);
  DetectorConfig g;
  g.target.hue_deg = 120;  // a green ball instead
  MarkerDetector green(g);
  EXPECT_LT((green.detect(m).target.px - Vec2(200, 100)).norm(), 0.3);
}

// Partial occlusion: a bar across the ball. The centroid shifts to the visible part; the
// sphere fit finds the true centre.
TEST(Detector, PartialOcclusionKeepsTheCentreWithSphereFit) {
  CameraModel cam;  // 320 x 240
  const Vec2 target(200.3, 110.6);
  const double r = 16;
  cv::Mat m = canvas();
  disc(m, target, r, kRed);
  cv::rectangle(m, cv::Point(150, 112), cv::Point(260, 124), kGrey, cv::FILLED);
  disc(m, {90, 150}, 8, kWhite);
  MarkerDetector dut;
  const CameraView fit = dut.detect(m, &cam);
  ASSERT_TRUE(fit.target.visible);
  EXPECT_LT((fit.target.px - target).norm(), 0.6);
  DetectorConfig c;
  c.centre = DetectorConfig::Centre::Centroid;
  MarkerDetector centroid(c);
  const CameraView plain = centroid.detect(m, &cam);
  ASSERT_TRUE(plain.target.visible);
  EXPECT_GT((plain.target.px - target).norm(), 2.0) << "the centroid is biased by the bar";
}

// A section holding the detector's keys under `detector.`, as rendered and captured do.
struct WithDetector {
  DetectorConfig detector;
  static Fields<WithDetector> fields() {
    return param::group("detector.", &WithDetector::detector, DetectorConfig::fields());
  }
};

TEST(Detector, ConfigFromParamsAndErrors) {
  const Schema schema = schema_of<WithDetector>();
  const DetectorConfig d = load<WithDetector>(test::make_params(schema, "vision")).detector;
  EXPECT_EQ(d.target.hue_tol_deg, DetectorConfig{}.target.hue_tol_deg);
  EXPECT_EQ(d.morph_px, 3);
  EXPECT_EQ(d.centre, DetectorConfig::Centre::Sphere);
  const auto bad = test::make_params(
      schema, "vision", {{"detector.target.sat_min", 0.9}, {"detector.target.sat_max", 0.5}});
  try {
    load<WithDetector>(bad).detector.check(bad);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("vision.detector.target.sat_min: is above"),
              std::string::npos)
        << e.what();
  }
}

// The reference the detector's shortcuts (the colour table, the grid of pitch morph_px, the
// boxes around the grid's hits) must reproduce: OpenCV's HSV conversion and colour threshold of
// the whole image, opening and closing of the whole mask, its largest blob's centroid.
// Written here from the documented steps, independent of detector.cpp.
MarkerSighting reference_centroid(const cv::Mat& bgr, const ColourRange& r, int morph) {
  cv::Mat hsv, mask, mask2;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const double s0 = r.sat_min * 255, s1 = r.sat_max * 255, v0 = r.val_min * 255,
               v1 = r.val_max * 255;
  if (r.hue_tol_deg >= 180) {
    cv::inRange(hsv, cv::Scalar(0, s0, v0), cv::Scalar(180, s1, v1), mask);
  } else {
    const double lo = std::fmod(r.hue_deg - r.hue_tol_deg + 720.0, 360.0);
    const double hi = std::fmod(r.hue_deg + r.hue_tol_deg + 720.0, 360.0);
    if (lo <= hi) {
      cv::inRange(hsv, cv::Scalar(lo / 2, s0, v0), cv::Scalar(hi / 2, s1, v1), mask);
    } else {
      cv::inRange(hsv, cv::Scalar(lo / 2, s0, v0), cv::Scalar(180, s1, v1), mask);
      cv::inRange(hsv, cv::Scalar(0, s0, v0), cv::Scalar(hi / 2, s1, v1), mask2);
      mask |= mask2;
    }
  }
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, {morph, morph});
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, k);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, k);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
  int best = 0;
  for (int i = 1; i < n; ++i)
    if (!best || stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA))
      best = i;
  MarkerSighting s;
  if (!best || stats.at<int>(best, cv::CC_STAT_AREA) < DetectorConfig{}.min_area_px) return s;
  const int x = stats.at<int>(best, cv::CC_STAT_LEFT), y = stats.at<int>(best, cv::CC_STAT_TOP);
  if (x == 0 || y == 0 || x + stats.at<int>(best, cv::CC_STAT_WIDTH) == bgr.cols ||
      y + stats.at<int>(best, cv::CC_STAT_HEIGHT) == bgr.rows)
    return s;
  s.visible = true;
  s.area_px = stats.at<int>(best, cv::CC_STAT_AREA);
  s.px = Vec2(centroids.at<double>(best, 0) + 0.5, centroids.at<double>(best, 1) + 0.5);
  return s;
}

// Rendered images of random rigs and poses, and synthetic ones with specks, a second red blob
// and markers at the border: the detector (its windows, its own opening and closing) gives the
// reference's answer (OpenCV's morphology over the whole image), to rounding, for several
// kernel sizes.
TEST(Detector, ShortcutsGiveTheWholeImageResult) {
  DetectorConfig c;
  c.centre = DetectorConfig::Centre::Centroid;
  Rng rng(episode_seed(20261217, 0));
  std::uniform_real_distribution<double> u(-1, 1);
  SceneRenderer renderer;
  std::vector<cv::Mat> images;
  for (int r = 0; r < 6; ++r) {
    const CameraRig rig = test::random_rig(rng);
    for (int i = 0; i < 10; ++i) {
      const Vec3 tip(450 + 200 * u(rng), 150 * u(rng), 600 + 150 * u(rng));
      test::SceneRobot robot(tip, tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
      Image img;
      renderer.render(robot, rig.cameras[i % 2], img);
      images.push_back(as_mat(img).clone());
    }
  }
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> v(0, 1);
  for (int i = 0; i < 30; ++i) {
    cv::Mat m = canvas();
    disc(m, {320 * v(g), 240 * v(g)}, 3 + 15 * v(g), kWhite);
    disc(m, {320 * v(g), 240 * v(g)}, 3 + 20 * v(g), kRed);
    disc(m, {320 * v(g), 240 * v(g)}, 2 + 8 * v(g), kRed);  // a second, mostly smaller red blob
    for (int k = 0; k < 40; ++k)                            // specks the opening removes
      m.at<cv::Vec3b>(static_cast<int>(240 * v(g)), static_cast<int>(320 * v(g))) =
          k % 2 ? cv::Vec3b(13, 13, 230) : cv::Vec3b(250, 250, 250);
    images.push_back(m);
  }
  for (const int morph : {3, 2, 4, 5}) {
    c.morph_px = morph;
    MarkerDetector dut(c);
    int visible = 0;
    for (std::size_t i = 0; i < images.size(); ++i) {
      const CameraView got = dut.detect(images[i]);
      const MarkerSighting want[2] = {reference_centroid(images[i], c.tip, c.morph_px),
                                      reference_centroid(images[i], c.target, c.morph_px)};
      const MarkerSighting* have[2] = {&got.tip, &got.target};
      for (int m = 0; m < 2; ++m) {
        SCOPED_TRACE("morph_px " + std::to_string(morph) + ", image " + std::to_string(i) +
                     (m ? " target" : " tip"));
        ASSERT_EQ(have[m]->visible, want[m].visible);
        if (!want[m].visible) continue;
        ++visible;
        EXPECT_NEAR(have[m]->area_px, want[m].area_px, 1e-9);
        EXPECT_LT((have[m]->px - want[m].px).norm(), 1e-6);
      }
    }
    EXPECT_GT(visible, 100);  // most markers are in view: the comparison is not empty
  }
}

// Rendered observe() detects on the frame as GL draws it (B G R A, one buffer per camera): the
// same sightings as on the B G R image render() gives, to the bit, sphere fit included.
TEST(Detector, BgraFrameGivesTheSameSightingsAsBgr) {
  MarkerDetector dut;
  Rng rng(episode_seed(20261219, 0));
  std::uniform_real_distribution<double> u(-1, 1);
  SceneRenderer renderer;
  std::array<std::vector<std::uint8_t>, 2> frames;
  int visible = 0;
  for (int r = 0; r < 4; ++r) {
    const CameraRig rig = test::random_rig(rng);
    for (int i = 0; i < 10; ++i) {
      const Vec3 tip(450 + 200 * u(rng), 150 * u(rng), 600 + 150 * u(rng));
      test::SceneRobot robot(tip, tip + Vec3(150 + 125 * (u(rng) + 1), 200 * u(rng), 150 * u(rng)));
      const CameraModel& camera = rig.cameras[i % 2];
      Image img;
      renderer.render(robot, camera, img);
      renderer.render_bgra(robot.shapes(), camera, robot.mount_pose(), frames[i % 2]);
      const cv::Mat bgra(camera.height, camera.width, CV_8UC4, frames[i % 2].data());
      cv::Mat bgr;
      cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
      ASSERT_EQ(cv::norm(bgr, as_mat(img), cv::NORM_INF), 0) << "the same pixels";
      const CameraView want = dut.detect(img, &camera), got = dut.detect(bgra, &camera);
      const MarkerSighting* pairs[2][2] = {{&want.tip, &got.tip}, {&want.target, &got.target}};
      for (const auto& [a, b] : pairs) {
        ASSERT_EQ(a->visible, b->visible);
        EXPECT_EQ(a->why, b->why);
        if (!a->visible) continue;
        ++visible;
        EXPECT_EQ(a->px, b->px);
        EXPECT_EQ(a->area_px, b->area_px);
        EXPECT_EQ(a->radius_px, b->radius_px);
      }
    }
  }
  EXPECT_GT(visible, 40);
}

// On rendered images the detector finds the silhouette centres that project_sphere computes.
TEST(Detector, OnRenderedImagesMatchesGeometry) {
  test::SceneRobot robot({450, 0, 600}, {700, 60, 650});
  const CameraRig rig = test::standard_rig();
  SceneRenderer renderer;
  MarkerDetector dut;
  Image img;
  for (int c = 0; c < 2; ++c) {
    renderer.render(robot, rig.cameras[c], img);
    const CameraView v = dut.detect(img, &rig.cameras[c]);
    const auto tip =
        project_sphere(rig.cameras[c], robot.mount_pose(), robot.tip_marker(), robot.marker_radius);
    const auto target =
        project_sphere(rig.cameras[c], robot.mount_pose(), robot.target(), robot.target_radius);
    ASSERT_TRUE(v.tip.visible && v.target.visible);
    EXPECT_LT((v.tip.px - tip->centre).norm(), 1.0);  // behind the tool rod
    EXPECT_LT((v.target.px - target->centre).norm(), 0.5);
    EXPECT_NEAR(v.target.area_px, target->area_px, 0.1 * target->area_px);
    const double r = std::sqrt(target->area_px / M_PI);
    EXPECT_NEAR(v.target.radius_px, r, 0.04 * r);
  }
}

}  // namespace
}  // namespace calfree::vision
