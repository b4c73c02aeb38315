// The Vision contract the SDK enforces for every backend: observe() hands on the backend's
// observation only when each marker reported visible sits at a finite pixel inside its camera's
// image (the sizes of the rig the backend gave its base) with finite, non-negative sizes, and
// its times are finite (a frame time may be unknown: NaN).
#include <gtest/gtest.h>
#include <calfree/vision.hpp>

#include "plugin_fault.hpp"

namespace calfree {
namespace {

using test::kInf;
using test::kNaN;
using test::plugin_fault;

// Camera A 320 x 240, camera B 640 x 480: each sighting is checked against its own camera.
CameraRig two_sizes() {
  CameraRig rig;
  rig.cameras[1].width = 640;
  rig.cameras[1].height = 480;
  return rig;
}

// A backend that reports what the test sets: both markers seen in both cameras, at first.
class Scripted final : public Vision {
 public:
  Scripted() : Vision(two_sizes()) {
    for (CameraView& v : reported.cameras) {
      v.tip = {true, Vec2(160, 120), 50, 4};
      v.target = {true, Vec2(100, 80), 300, 10};
    }
    reported.time_s = 1.5;
  }
  Observation reported;

 protected:
  Observation do_observe() override { return reported; }
};

std::string fault(Scripted& v) {
  return plugin_fault(PluginKind::Vision, [&] { v.observe(); });
}

TEST(VisionContract, ASoundObservationPassesAsItIs) {
  Scripted v;
  v.reported.frame_time_s = {1.25, kNaN};  // a frame time the backend does not know
  // a marker not seen: its pixel and sizes mean nothing and are not checked
  v.reported.cameras[1].tip = {false, Vec2(kNaN, kInf), -1, kNaN, "behind the camera"};
  const Observation obs = v.observe();
  EXPECT_EQ(obs.cameras[0].target.px, Vec2(100, 80));
  EXPECT_EQ(obs.frame_time_s[0], 1.25);
  EXPECT_EQ(obs.cameras[1].tip.why, "behind the camera");
}

TEST(VisionContract, AVisibleMarkerOutsideItsImageIsAPluginFault) {
  Scripted v;
  v.reported.cameras[0].tip.px = Vec2(kNaN, kNaN);
  EXPECT_EQ(fault(v),
            "vision plugin returned the tip of camera A at (nan, nan) px, outside the 320 x 240 "
            "image");
  v.reported.cameras[0].tip.px = Vec2(160, 120);
  v.reported.cameras[1].target.px = Vec2(1e6, -1e6);
  EXPECT_EQ(fault(v),
            "vision plugin returned the target of camera B at (1000000, -1000000) px, outside the "
            "640 x 480 image");
  // the image's own size: inside B, outside A
  v.reported.cameras[1].target.px = Vec2(500, 300);
  EXPECT_EQ(fault(v), "");
  v.reported.cameras[0].target.px = Vec2(500, 300);
  EXPECT_EQ(fault(v),
            "vision plugin returned the target of camera A at (500, 300) px, outside the 320 x 240 "
            "image");
  // the edges belong to the image (pixel (i, j) covers [i, i+1) x [j, j+1))
  for (const Vec2& edge : {Vec2(0, 0), Vec2(320, 240)}) {
    v.reported.cameras[0].target.px = edge;
    EXPECT_EQ(fault(v), "") << edge.transpose();
  }
  for (const Vec2& past : {Vec2(-0.01, 10), Vec2(10, 240.01), Vec2(kInf, 10)}) {
    v.reported.cameras[0].target.px = past;
    EXPECT_NE(fault(v), "") << past.transpose();
  }
}

TEST(VisionContract, AVisibleMarkerOfANonFiniteOrNegativeSizeIsAPluginFault) {
  Scripted v;
  v.reported.cameras[1].target.radius_px = -2;
  EXPECT_EQ(fault(v),
            "vision plugin returned the target of camera B with radius_px -2, not a finite size "
            ">= 0");
  v.reported.cameras[1].target.radius_px = kNaN;
  EXPECT_NE(fault(v), "");
  v.reported.cameras[1].target.radius_px = 0;  // the backend cannot tell: fine
  v.reported.cameras[0].tip.area_px = kInf;
  EXPECT_EQ(fault(v),
            "vision plugin returned the tip of camera A with area_px inf, not a finite size >= 0");
}

TEST(VisionContract, NonFiniteTimesAreAPluginFault) {
  Scripted v;
  v.reported.time_s = kNaN;
  EXPECT_EQ(fault(v), "vision plugin returned an observation at time nan s, not finite");
  v.reported.time_s = 1.5;
  v.reported.frame_time_s[1] = kInf;
  EXPECT_EQ(fault(v),
            "vision plugin returned the frame time inf s of camera B, neither finite nor NaN "
            "(unknown)");
}

}  // namespace
}  // namespace calfree
