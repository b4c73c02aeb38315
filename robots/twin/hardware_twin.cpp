#include <calfree/twin/hardware_twin.hpp>

#include <fmt/format.h>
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
    : robot_(robot),
      scene_(scene_of(robot)),
      vision_(vision),
      link_(options.serial_link),
      ball_path_(std::move(options.ball_path)),
      start_time_s_(robot.state().time_s) {
  if (ball_path_) scene_.set_target(ball_path_(0.0, 0.0));
  if (options.http) {
    if (!vision_) throw std::invalid_argument("twin: cameras need a vision that renders images");
    vision_->observe();
    if (!vision_->last_images(pair_))
      throw std::invalid_argument("twin: the vision renders no images");
  }
  if (options.http && options.camera_sync) {
    // a round and its transport, plus a loaded machine
    const double wait_s =
        2.0 / options.mjpeg.fps + options.mjpeg.latency_s + options.mjpeg.jitter_s + 1.0;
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
      follow_ball_path();
      vision_->observe();
      if (!vision_->last_images(pair_)) return {};
    }
    return to_mat(pair_[static_cast<std::size_t>(index)]);
  };
  auto move_target = [this](const Vec3& p) {
    if (ball_path_) {
      spdlog::warn("twin: POST /target refused: the ball follows its path (--ball-path)");
      return false;
    }
    set_target(p);
    spdlog::info("twin: target ball moved to ({}, {}, {}) mm", p.x(), p.y(), p.z());
    return true;
  };
  server_ = std::make_unique<MjpegServer>(source, options.mjpeg, move_target,
                                          [this] { return truth_json(); });
}

HardwareTwin::~HardwareTwin() { stop(); }

void HardwareTwin::start() { device_->start(); }

void HardwareTwin::stop() {
  if (server_) server_->stop();
  device_->stop();
}

void HardwareTwin::follow_ball_path() {
  if (!ball_path_) return;
  const double t = robot_.state().time_s - start_time_s_;
  if (t <= ball_time_s_) return;
  scene_.set_target(ball_path_(t, t - ball_time_s_));
  ball_time_s_ = t;
}

std::string HardwareTwin::truth_json() {
  std::lock_guard lock(device_->robot_mutex());
  follow_ball_path();
  const Vec3 tip = scene_.tip_marker(), ball = scene_.target();
  return fmt::format(
      R"({{"time_s": {:.6f}, "tip_mm": [{:.4f}, {:.4f}, {:.4f}], "target_mm": [{:.4f}, {:.4f}, {:.4f}]}})",
      robot_.state().time_s, tip.x(), tip.y(), tip.z(), ball.x(), ball.y(), ball.z());
}

void HardwareTwin::set_target(const Vec3& position_mm) {
  std::lock_guard lock(device_->robot_mutex());
  scene_.set_target(position_mm);
}

}  // namespace calfree::twin
