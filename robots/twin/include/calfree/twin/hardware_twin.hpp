// HardwareTwin: the stand-in for the arm and its cameras that `calfree twin` runs, as a class so
// benchmarks can host it in-process (and read the simulation's ground truth). A simulated robot
// is served as a serial device (SerialDevice on a PtyLink) and its vision's rendered images as
// MJPEG streams (MjpegServer); POST /target moves the ball; GET /truth (loopback clients only)
// answers where the tip and the ball really are, as
//   {"time_s": robot time s, "tip_mm": [x, y, z], "target_mm": [x, y, z]}
// for the error figures of runs over the hardware path (section `truth`, --truth URL).
//
// Both camera images of one frame are rendered from one robot state: the producer thread renders
// the pair when it asks for camera 0, under the device's robot lock, and serves the second image
// for camera 1.
#pragma once

#include <calfree/robot.hpp>
#include <calfree/scene.hpp>
#include <calfree/twin/mjpeg_server.hpp>
#include <calfree/twin/pty.hpp>
#include <calfree/twin/serial_device.hpp>
#include <calfree/vision.hpp>

#include <array>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

namespace calfree::twin {

struct TwinOptions {
  std::string serial_link;  // symlink to the pty's device; empty: none (use link().path())
  bool http = true;         // serve the cameras
  MjpegOptions mjpeg;       // cameras is always 2
  DeviceOptions device;
  // Motion replies wait until both cameras have published a frame rendered after the move (up
  // to 2 frame periods), as a real arm reports done once settled while its cameras stream: an
  // observation right after the reply cannot show the arm before the move. Off: replies come at
  // once, and a frame rendered before the move may still be on its way (measured: 1 in 40
  // observations after a home at 25 fps; bench/robots/serial/hardware_figures).
  bool camera_sync = true;
  // Where the ball is at robot time t (s since the twin started), `dt` after the last call
  // (engine::Trajectory::at); empty: it stays where it is put. Evaluated before every camera
  // frame and truth answer; POST /target is refused while it is set.
  std::function<Vec3(double t, double dt)> ball_path;
};

class HardwareTwin {
 public:
  // `robot` needs a scene; with http, `vision` must render images (Vision::last_images). Both
  // must outlive the twin. Throws std::invalid_argument for a robot without a scene or a vision
  // without images, BackendError when the pty or the port cannot be opened.
  HardwareTwin(Robot& robot, Vision* vision, TwinOptions options);
  ~HardwareTwin();  // stops both
  HardwareTwin(const HardwareTwin&) = delete;
  HardwareTwin& operator=(const HardwareTwin&) = delete;

  // Starts serving the serial line (the cameras serve from construction on).
  void start();
  void stop();

  const PtyLink& link() const { return link_; }
  SerialDevice& device() { return *device_; }
  MjpegServer* server() { return server_.get(); }  // null without http
  SimScene& scene() { return scene_; }
  // Lock this to touch the robot or the scene while the twin runs.
  std::mutex& robot_mutex() { return device_->robot_mutex(); }
  // Moves the ball (under the lock), as POST /target does.
  void set_target(const Vec3& position_mm);
  // The body of GET /truth, now (takes the lock).
  std::string truth_json();

 private:
  void follow_ball_path();  // robot_mutex() held
  Robot& robot_;
  SimScene& scene_;
  Vision* vision_;
  PtyLink link_;
  std::unique_ptr<SerialDevice> device_;
  std::array<Image, 2> pair_;  // the producer thread's last rendered pair
  std::function<Vec3(double, double)> ball_path_;
  double start_time_s_ = 0, ball_time_s_ = 0;  // robot time at the start, at the last ball move
  std::unique_ptr<MjpegServer> server_;
};

}  // namespace calfree::twin
