// LiveView: does nothing (and says so) without a display; composes both cameras with the grid,
// the detections and J.
#include <gtest/gtest.h>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/live_view.hpp>

#include <opencv2/imgproc.hpp>

#include "support.hpp"

#include <cstdlib>

namespace calfree::vision {
namespace {

Observation sample_observation() {
  Observation obs;
  for (int c = 0; c < 2; ++c) {
    obs.cameras[c].tip = {true, Vec2(150, 130), 100};
    obs.cameras[c].target = {true, Vec2(220 - 60 * c, 90), 300};
  }
  obs.time_s = 1.5;
  return obs;
}

TEST(LiveView, WithoutDisplayIsInactiveAndHarmless) {
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  std::string why;
  EXPECT_FALSE(LiveView::display_available(&why));
  EXPECT_NE(why.find("DISPLAY"), std::string::npos);
  LiveView dut(test::standard_rig());
  EXPECT_FALSE(dut.active());
  EXPECT_TRUE(dut.show(nullptr, sample_observation()));
}

TEST(LiveView, UnansweringXDisplayIsInactive) {
  setenv("DISPLAY", ":97", 1);  // no X server there
  unsetenv("WAYLAND_DISPLAY");
  EXPECT_FALSE(LiveView::display_available());
  LiveView dut(test::standard_rig());
  EXPECT_FALSE(dut.active());
  unsetenv("DISPLAY");
}

TEST(LiveView, ComposeDrawsBothCamerasAndTheOverlay) {
  const CameraRig rig = test::standard_rig();
  std::array<Image, 2> images;
  for (auto& im : images) im = to_image(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0)));
  const cv::Mat out = LiveView::compose(rig, &images, sample_observation(), 2);
  EXPECT_EQ(out.cols, 2 * 320 * 2 + 8);
  EXPECT_GT(out.rows, 480);
  // the images were black: the overlay put grid lines, markers and text on both halves
  cv::Mat grey;
  cv::cvtColor(out, grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(grey(cv::Rect(0, 0, 640, 480))), 2000);
  EXPECT_GT(cv::countNonZero(grey(cv::Rect(648, 0, 640, 480))), 2000);
  // without images and with nothing seen it still composes
  const cv::Mat blank = LiveView::compose(rig, nullptr, Observation{}, 1);
  EXPECT_EQ(blank.cols, 2 * 320 + 8);
}

}  // namespace
}  // namespace calfree::vision
