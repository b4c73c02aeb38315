// MjpegServer: network cameras for the twin. Serves camera images as MJPEG over HTTP
// (multipart/x-mixed-replace), the format IP cameras speak and cv::VideoCapture reads through
// CAP_FFMPEG:
//   GET /camera/N.mjpg   the stream of camera N (0-based)
//   GET /camera/N.jpg    one JPEG, the newest frame
//   POST /target?x=..&y=..&z=..   moves the target ball (mm), when a target handler is set
//   GET /truth           the ground truth as JSON, when a truth source is set; answered to
//                        loopback clients only (403 to others), whatever the bind address
//   GET /                a short text index
//
// One producer thread calls the frame source for every camera at `fps` and encodes each image
// once; every client gets the newest encoded frame, so the frame source is called from that one
// thread only (an OSMesa renderer can keep its context there) and clients cost no renders.
// Binds to 127.0.0.1 unless told otherwise, and logs where it listens.
#pragma once

#include <calfree/types.hpp>

#include <opencv2/core.hpp>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace httplib {
class Server;
}

namespace calfree::twin {

struct MjpegOptions {
  std::string host = "127.0.0.1";  // bind address; anything but loopback is logged as a warning
  int port = 0;                    // 0: any free port (see MjpegServer::port())
  int cameras = 2;
  double fps = 25;        // frames produced per second per camera
  int jpeg_quality = 85;  // 0..100
  // A frame is published latency_s + U(0, jitter_s) after its image was taken (rendered), in
  // the order taken, as a network camera's exposure, encoding and transport delay it: s.
  double latency_s = 0;
  double jitter_s = 0;
  std::uint64_t seed = 1;  // of the jitter
};

class MjpegServer {
 public:
  // The image of camera `index` now: 8-bit BGR (or grey). An empty Mat skips this frame.
  using FrameSource = std::function<cv::Mat(int index)>;
  // Moves the target ball; false if the position is refused.
  using TargetHandler = std::function<bool(const Vec3& position_mm)>;
  // The body of GET /truth (JSON).
  using TruthSource = std::function<std::string()>;

  // Binds and starts serving. Throws BackendError if the address cannot be bound,
  // std::invalid_argument for options out of range.
  MjpegServer(FrameSource source, MjpegOptions options = {}, TargetHandler target = {},
              TruthSource truth = {});
  ~MjpegServer();  // stops and joins
  MjpegServer(const MjpegServer&) = delete;
  MjpegServer& operator=(const MjpegServer&) = delete;

  void stop();
  int port() const { return port_; }
  const std::string& host() const { return opt_.host; }
  // "http://127.0.0.1:PORT/camera/N.mjpg"
  std::string stream_url(int index) const;
  std::string snapshot_url(int index) const;
  std::string truth_url() const;  // "http://127.0.0.1:PORT/truth"
  std::uint64_t frames_produced() const { return produced_.load(); }
  // Waits until every camera has published a frame whose production began after this call (the
  // next full round of the producer); false on timeout or when stopping.
  bool wait_fresh_frames(double timeout_s);
  std::uint64_t frames_sent() const { return sent_.load(); }

 private:
  struct Slot {
    std::shared_ptr<const std::vector<std::uint8_t>> jpeg;
    std::uint64_t serial = 0;
  };
  void produce(std::stop_token st);
  // Publishes a round of encoded frames (one per camera, null: skipped).
  void publish(std::vector<std::shared_ptr<const std::vector<std::uint8_t>>>& round);
  // Waits for a frame of camera `index` newer than `after`; nullptr when stopping.
  std::shared_ptr<const std::vector<std::uint8_t>> wait_frame(int index, std::uint64_t& after);

  FrameSource source_;
  MjpegOptions opt_;
  TargetHandler target_;
  TruthSource truth_;
  std::unique_ptr<httplib::Server> server_;
  int port_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Slot> slots_;
  std::uint64_t rounds_started_ = 0, rounds_done_ = 0;  // producer rounds (all cameras), under mu_
  std::atomic<bool> stopping_{false};
  std::atomic<std::uint64_t> produced_{0}, sent_{0};
  std::jthread producer_, listener_;
};

}  // namespace calfree::twin
