// Recorder: PNG sequences and MJPEG videos of both cameras, readable back by OpenCV.
#include <gtest/gtest.h>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/recorder.hpp>
#include <calfree/vision/renderer.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "support.hpp"

#include <unistd.h>
#include <filesystem>
#include <fstream>

namespace calfree::vision {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("calfree_vision_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::array<Image, 2> frames(int i) {
  std::array<Image, 2> out;
  for (int c = 0; c < 2; ++c) {
    cv::Mat m(120 + 40 * c, 160, CV_8UC3, cv::Scalar(10 * i, 20 * c, 200));
    out[c] = to_image(m);
  }
  return out;
}

class NoImages : public Vision {
 public:
  NoImages() : Vision(CameraRig{}) {}

 protected:
  Observation do_observe() override { return {}; }
};

TEST(Recorder, PngSequences) {
  const fs::path dir = fresh_dir("png");
  Recorder dut(dir / "run");
  for (int i = 0; i < 3; ++i) dut.write(frames(i));
  EXPECT_EQ(dut.frames(), 3);
  EXPECT_EQ(dut.source(0), (dir / "run" / "a_%06d.png").string());
  const cv::Mat a2 = cv::imread((dir / "run" / "a_000002.png").string());
  const cv::Mat b0 = cv::imread((dir / "run" / "b_000000.png").string());
  ASSERT_FALSE(a2.empty());
  ASSERT_FALSE(b0.empty());
  EXPECT_EQ(b0.rows, 160);
  EXPECT_EQ(cv::norm(a2, as_mat(frames(2)[0]), cv::NORM_INF), 0);  // lossless
  EXPECT_FALSE(fs::exists(dir / "run" / "a_000003.png"));
  fs::remove_all(dir);
}

TEST(Recorder, MjpegVideos) {
  const fs::path dir = fresh_dir("avi");
  {
    Recorder dut(dir, RecordFormat::Video, 15);
    for (int i = 0; i < 4; ++i) dut.write(frames(i));
    EXPECT_EQ(dut.source(1), (dir / "b.avi").string());
  }
  cv::VideoCapture cap((dir / "b.avi").string());
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FOURCC)),
            cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
  int n = 0;
  cv::Mat f;
  while (cap.read(f)) {
    EXPECT_EQ(f.rows, 160);
    EXPECT_LT(cv::norm(f, as_mat(frames(n)[1]), cv::NORM_INF), 12);  // lossy, but close
    ++n;
  }
  EXPECT_EQ(n, 4);
  fs::remove_all(dir);
}

TEST(Recorder, BackendWithoutImagesRecordsNothing) {
  const fs::path dir = fresh_dir("none");
  Recorder dut(dir);
  NoImages vision;
  EXPECT_FALSE(dut.write(vision));
  EXPECT_EQ(dut.frames(), 0);
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

TEST(Recorder, UnwritableFolderIsABackendError) {
  const fs::path file = fresh_dir("file");
  { std::ofstream(file.string()) << "x"; }
  EXPECT_THROW(Recorder(file / "sub"), BackendError);
  fs::remove(file);
}

}  // namespace
}  // namespace calfree::vision
