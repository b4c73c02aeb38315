#include <calfree/vision/detector.hpp>
#include <calfree/vision/recorder.hpp>

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <system_error>

namespace calfree::vision {

struct Recorder::Writers {
  std::array<cv::VideoWriter, 2> video;
};

Recorder::Recorder(std::filesystem::path dir, RecordFormat format, double fps)
    : dir_(std::move(dir)), format_(format), fps_(fps), writers_(std::make_unique<Writers>()) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_))
    throw BackendError("recorder: cannot create folder '" + dir_.string() +
                       "': " + (ec ? ec.message() : "not a folder"));
}

Recorder::~Recorder() = default;

std::string Recorder::source(int cam) const {
  const char* name = cam == 0 ? "a" : "b";
  if (format_ == RecordFormat::Png) return (dir_ / (std::string(name) + "_%06d.png")).string();
  return (dir_ / (std::string(name) + ".avi")).string();
}

bool Recorder::write(const Vision& vision) {
  std::array<Image, 2> images;
  if (!vision.last_images(images)) {
    if (!warned_) spdlog::warn("recorder: this vision backend has no images; nothing recorded");
    warned_ = true;
    return false;
  }
  write(images);
  return true;
}

void Recorder::write(const std::array<Image, 2>& images) {
  for (int c = 0; c < 2; ++c) {
    const cv::Mat m = as_mat(images[c]);
    if (m.empty())
      throw BackendError("recorder: camera " + std::string(1, "AB"[c]) + " image is empty");
    if (format_ == RecordFormat::Png) {
      char path[4096];
      std::snprintf(path, sizeof path, source(c).c_str(), frames_);
      if (!cv::imwrite(path, m)) throw BackendError(std::string("recorder: cannot write ") + path);
      continue;
    }
    cv::VideoWriter& w = writers_->video[c];
    if (!w.isOpened()) {
      w.open(source(c), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps_,
             m.size(), {cv::VIDEOWRITER_PROP_QUALITY, 95});
      if (!w.isOpened()) throw BackendError("recorder: cannot open video file " + source(c));
    }
    w.write(m);
  }
  ++frames_;
}

}  // namespace calfree::vision
