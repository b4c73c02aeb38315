#include <calfree/twin/hardware_twin.hpp>

#include <spdlog/spdlog.h>

#include <stdexcept>

namespace calfree::twin {
namespace {

SimScene& scene_of(Robot& robot) {
  SimScene* s = robot.scene();
  if (!s) throw std::invalid_argument("twin: the robot has no simulated scene");
  return *s;
}

cv::Mat to_mat(const Image& img) {
  if (img.empty()) return {};
  return cv::Mat(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.bgr.data())).clone();
}

}  // namespace

HardwareTwin::HardwareTwin(Robot& robot, Vision* vision, TwinOptions options)
    : robot_(robot), scene_(scene_of(robot)), vision_(vision), link_(options.serial_link) {
  if (options.http) {
    if (!vision_) throw std::invalid_argument("twin: cameras need a vision that renders images");
    vision_->observe();
    if (!vision_->last_images(pair_))
      throw std::invalid_argument("twin: the vision renders no images");
  }
  if (options.http && options.camera_sync) {
    const double wait_s = 2.0 / options.mjpeg.fps + 1.0;  // a round, plus a loaded machine
    options.device.after_motion = [this, wait_s] {
      if (server_) server_->wait_fresh_frames(wait_s);
    };
  }
  device_ = std::make_unique<SerialDevice>(robot_, link_.release_master(), options.device);
  if (!options.http) return;
  options.mjpeg.cameras = 2;
  auto source = [this](int index) -> cv::Mat {
    if (index == 0) {
      std::lock_guard lock(device_->robot_mutex());
      vision_->observe();
      if (!vision_->last_images(pair_)) return {};
    }
    return to_mat(pair_[static_cast<std::size_t>(index)]);
  };
  auto move_target = [this](const Vec3& p) {
    set_target(p);
    spdlog::info("twin: target ball moved to ({}, {}, {}) mm", p.x(), p.y(), p.z());
    return true;
  };
  server_ = std::make_unique<MjpegServer>(source, options.mjpeg, move_target);
}

HardwareTwin::~HardwareTwin() { stop(); }

void HardwareTwin::start() { device_->start(); }

void HardwareTwin::stop() {
  if (server_) server_->stop();
  device_->stop();
}

void HardwareTwin::set_target(const Vec3& position_mm) {
  std::lock_guard lock(device_->robot_mutex());
  scene_.set_target(position_mm);
}

}  // namespace calfree::twin
