// The captured backend: every bad source gives a precise error naming it; recordings replay
// (PNG: identical detections, MJPEG: within 1 px); an MJPEG stream over HTTP (a small server in
// this test) is drained to its newest frame and reopened when it drops.
#include <gtest/gtest.h>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/recorder.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "captured_vision.hpp"
#include "rendered_vision.hpp"
#include "support.hpp"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <regex>
#include <thread>

namespace calfree {
namespace {

namespace fs = std::filesystem;

Params params(std::vector<std::string> sources, std::map<std::string, ParamValue> more = {}) {
  more["sources"] = std::move(sources);
  return test::make_params(calfree::schema_of<CapturedVision::Parameters>(), "vision", more);
}

// Runs `make` and returns the BackendError's message ("" if none was thrown).
template <typename F>
std::string backend_error(F make) {
  try {
    make();
  } catch (const BackendError& e) {
    return e.what();
  }
  return "";
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("calfree_captured_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A frame with the white tip at the centre and the red target at a column that encodes `index`.
cv::Mat numbered_frame(int index) {
  cv::Mat m(240, 320, CV_8UC3, cv::Scalar(38, 30, 30));
  cv::circle(m, {160, 120}, 8, cv::Scalar(250, 250, 250), cv::FILLED);
  cv::circle(m, {40 + 10 * (index % 25), 60}, 10, cv::Scalar(13, 13, 230), cv::FILLED);
  return m;
}
int frame_index(const Observation& obs) {
  return static_cast<int>(std::lround((obs.cameras[0].target.px.x() - 40.5) / 10));
}

TEST(Captured, SourcesMustBeTwo) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  EXPECT_THROW(CapturedVision(params({"0"}), {rig, robot}), ConfigError);
  EXPECT_THROW(CapturedVision(params({"0", "1", "2"}), {rig, robot}), ConfigError);
  EXPECT_THROW(CapturedVision(params({"0", ""}), {rig, robot}), ConfigError);
  try {
    CapturedVision(params({"frames/a_%s.png", "0"}), {rig, robot});
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("needs exactly one %d or %0Nd"), std::string::npos);
  }
}

TEST(Captured, EachBadSourceIsNamed) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const fs::path dir = fresh_dir("bad");
  cv::imwrite((dir / "ok_000000.png").string(), numbered_frame(0));
  const std::string ok = (dir / "ok_%06d.png").string();
  auto open = [&](const std::string& a, const std::string& b) {
    return backend_error([&] {
      CapturedVision(params({a, b}, {{"timeout_s", 2.0}}), {rig, robot});
    });
  };
  EXPECT_EQ(open(ok, "/nonexistent/run.avi"),
            "vision 'captured': camera B source '/nonexistent/run.avi' (video file): cannot "
            "open: no such file");
  EXPECT_EQ(open((dir / "none_%04d.png").string(), ok),
            "vision 'captured': camera A source '" + (dir / "none_%04d.png").string() +
                "' (image sequence): cannot open: no file matches the pattern (indices 0 to 999)");
  // a file that is not a video
  std::ofstream((dir / "junk.avi").string()) << "not a video";
  EXPECT_NE(open(ok, (dir / "junk.avi").string()).find("camera B source"), std::string::npos);
  EXPECT_EQ(open("97", ok), "vision 'captured': camera A source '97' (camera device): cannot open");
  // nothing listens on this port
  const std::string url = "http://127.0.0.1:9/stream.mjpg";
  EXPECT_EQ(open(ok, url),
            "vision 'captured': camera B source '" + url + "' (stream URL): cannot open");
  fs::remove_all(dir);
}

TEST(Captured, WrongFrameSizeAndEndOfRecordingAreErrors) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  const fs::path dir = fresh_dir("size");
  for (int i = 0; i < 2; ++i) {
    cv::imwrite((dir / ("a_" + std::to_string(i) + ".png")).string(), numbered_frame(i));
    cv::Mat small;
    cv::resize(numbered_frame(i), small, {160, 120});
    cv::imwrite((dir / ("b_" + std::to_string(i) + ".png")).string(), small);
  }
  const std::string a = (dir / "a_%d.png").string(), b = (dir / "b_%d.png").string();
  CapturedVision wrong(params({a, b}), {rig, robot});
  EXPECT_EQ(backend_error([&] { wrong.observe(); }),
            "vision 'captured': camera B source '" + b +
                "' (image sequence): delivers 160x120 frames but camera B is 320x240 in the "
                "cameras section");
  CapturedVision twice(params({a, a}), {rig, robot});
  EXPECT_EQ(frame_index(twice.observe()), 0);
  EXPECT_EQ(frame_index(twice.observe()), 1);
  EXPECT_EQ(backend_error([&] { twice.observe(); }),
            "vision 'captured': camera A source '" + a +
                "' (image sequence): no more frames after 2 (end of the recording)");
  fs::remove_all(dir);
}

// A rendered run recorded to PNG and to MJPEG, replayed through captured.
TEST(Captured, RecordingsReplay) {
  const CameraRig rig = test::standard_rig();
  test::SceneRobot robot;
  RenderedVision live(test::make_params(calfree::schema_of<RenderedVision::Parameters>(), "vision"),
                      {rig, robot});
  const fs::path dir = fresh_dir("replay");
  vision::Recorder png(dir / "png");
  std::optional<vision::Recorder> avi(std::in_place, dir / "avi", vision::RecordFormat::Video, 10);
  Rng rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Observation> seen;
  for (int i = 0; i < 8; ++i) {
    const Vec3 tip(450 + 150 * u(rng), 100 * u(rng), 600 + 100 * u(rng));
    robot.set_tip(tip);
    robot.set_target(tip + Vec3(250 + 80 * u(rng), 120 * u(rng), 90 * u(rng)));
    seen.push_back(live.observe());
    ASSERT_TRUE(png.write(live));
    ASSERT_TRUE(avi->write(live));
  }
  test::NoSceneRobot hw;
  {
    CapturedVision replay(params({png.source(0), png.source(1)}), {rig, hw});
    int complete = 0;
    for (const Observation& want : seen) {
      const Observation got = replay.observe();
      complete += want.complete();
      for (int c = 0; c < 2; ++c) {
        for (auto [w, g] : {std::pair{want.cameras[c].tip, got.cameras[c].tip},
                            std::pair{want.cameras[c].target, got.cameras[c].target}}) {
          EXPECT_EQ(w.visible, g.visible);
          EXPECT_EQ(w.px, g.px) << "PNG replay is exact";
          EXPECT_EQ(w.area_px, g.area_px);
        }
      }
    }
    EXPECT_GE(complete, 6);
  }
  {
    avi.reset();  // closes (finishes) the video files
    CapturedVision replay(
        params({(dir / "avi" / "a.avi").string(), (dir / "avi" / "b.avi").string()}), {rig, hw});
    for (const Observation& want : seen) {
      const Observation got = replay.observe();
      for (int c = 0; c < 2; ++c) {
        for (auto [w, g] : {std::pair{want.cameras[c].tip, got.cameras[c].tip},
                            std::pair{want.cameras[c].target, got.cameras[c].target}}) {
          ASSERT_EQ(w.visible, g.visible);
          if (w.visible) {
            EXPECT_LT((w.px - g.px).norm(), 1.0) << "MJPEG replay within 1 px";
          }
        }
      }
    }
    EXPECT_NE(backend_error([&] { replay.observe(); }).find("no more frames after 8"),
              std::string::npos);
  }
  fs::remove_all(dir);
}

// A minimal MJPEG-over-HTTP server, as IP cameras serve: multipart/x-mixed-replace JPEG parts.
// On each connection it sends a burst of `burst` frames at once, then one frame every `gap_ms`,
// and drops the connection after `drop_after` frames (0: never). With `hold_ms` the burst waits
// that long after the headers: frames that were "sent" long ago and arrive at once, late.
class MjpegServer {
 public:
  MjpegServer(int burst, int gap_ms, int drop_after, bool accept_again, int hold_ms = 0)
      : burst_(burst),
        gap_ms_(gap_ms),
        drop_after_(drop_after),
        hold_ms_(hold_ms),
        accept_again_(accept_again) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    socklen_t len = sizeof addr;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    ::listen(fd_, 4);
    thread_ = std::thread([this] { run(); });
  }
  ~MjpegServer() {
    stop_ = true;
    close_listener();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/video.mjpg"; }
  int latest() const { return latest_; }  // index of the newest frame sent
  int connections() const { return connections_; }

 private:
  void run() {
    do {
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      ++connections_;
      serve(c);
      ::close(c);
    } while (accept_again_ && !stop_);
    close_listener();  // gone for good: reconnections are refused
  }
  void close_listener() {
    const int fd = fd_.exchange(-1);
    if (fd < 0) return;
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
  }
  void serve(int c) {
    char buf[2048];
    ::recv(c, buf, sizeof buf, 0);  // the request; its content does not matter
    const std::string head =
        "HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=calfree\r\n\r\n";
    if (!send_all(c, head)) return;
    if (hold_ms_ > 0) {  // the burst, encoded now, sent at once after the hold
      std::string burst;
      for (int k = 0; k < burst_; ++k) burst += part(k);
      std::this_thread::sleep_for(std::chrono::milliseconds(hold_ms_));
      if (!send_all(c, burst)) return;
      latest_ = burst_ - 1;
    }
    for (int k = hold_ms_ > 0 ? burst_ : 0; !stop_; ++k) {
      if (drop_after_ && k >= drop_after_) return;
      if (k >= burst_) std::this_thread::sleep_for(std::chrono::milliseconds(gap_ms_));
      if (!send_all(c, part(k))) return;
      latest_ = k;
    }
  }
  // frame k as one part of the multipart stream
  static std::string part(int k) {
    std::vector<uchar> jpg;
    cv::imencode(".jpg", numbered_frame(k), jpg, {cv::IMWRITE_JPEG_QUALITY, 95});
    return "--calfree\r\nContent-Type: image/jpeg\r\nContent-Length: " +
           std::to_string(jpg.size()) + "\r\n\r\n" +
           std::string(reinterpret_cast<char*>(jpg.data()), jpg.size()) + "\r\n";
  }
  static bool send_all(int c, const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(c, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<std::size_t>(n);
    }
    return true;
  }
  int burst_, gap_ms_, drop_after_, hold_ms_;
  bool accept_again_;
  std::atomic<int> fd_{-1};
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> latest_{-1}, connections_{0};
  std::thread thread_;
};

TEST(Captured, HttpStreamReadInlineIsDrainedToItsNewestFrame) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  MjpegServer a(10, 150, 0, false), b(10, 150, 0, false);
  // drain_wait_s well above a buffered grab, well below the 150 ms between new frames
  CapturedVision dut(
      params({a.url(), b.url()}, {{"reader", std::string("inline")}, {"drain_wait_s", 0.05}}),
      {rig, robot});
  for (int i = 0; i < 2; ++i) {
    const Observation obs = dut.observe();
    ASSERT_TRUE(obs.complete());
    const int got = frame_index(obs);
    EXPECT_GE(got, 10) << "the burst was buffered: drained";
    EXPECT_GE(got, a.latest() - 1) << "the newest frame, or the one before it";
  }
  // without draining the first buffered frame comes first
  MjpegServer c(10, 150, 0, false), d(10, 150, 0, false);
  CapturedVision stale(params({c.url(), d.url()},
                              {{"reader", std::string("inline")}, {"drain", std::string("never")}}),
                       {rig, robot});
  EXPECT_EQ(frame_index(stale.observe()), 0);
}

// The default reader: each stream is read on its own thread. An observation takes a frame that
// came after it was asked for (never a buffered one, never one twice), from each camera, and
// says when each came.
TEST(Captured, HttpStreamsReadOnThreadsGiveTheNewestFrameOfEachWithItsTime) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  // the burst of 10 arrives at once 400 ms after connecting, after the first observation was
  // asked for: old frames arriving late, which must not be taken
  MjpegServer a(10, 150, 0, false, 400), b(10, 150, 0, false, 400);
  // as for reading inline: drain_wait_s well above a buffered read (even on a loaded machine),
  // well below the 150 ms between new frames
  CapturedVision dut(params({a.url(), b.url()}, {{"drain_wait_s", 0.05}}), {rig, robot});
  int last = -1;
  double last_time = -1;
  for (int i = 0; i < 4; ++i) {
    const Observation obs = dut.observe();
    ASSERT_TRUE(obs.complete());
    const int got = frame_index(obs);
    if (i == 0) {
      EXPECT_GE(got, 10) << "not one of the burst, buffered before the observation";
    }
    EXPECT_GT(got, last) << "a frame is taken once";
    EXPECT_GE(got, a.latest() - 1) << "the newest frame, or the one before it";
    for (int c = 0; c < 2; ++c) {
      ASSERT_TRUE(std::isfinite(obs.frame_time_s[c]));
      EXPECT_LE(obs.frame_time_s[c], obs.time_s);
      EXPECT_GT(obs.frame_time_s[c], last_time);
    }
    // each camera sends every 150 ms: the pair is at most one period apart
    EXPECT_LT(std::abs(obs.frame_time_s[0] - obs.frame_time_s[1]), 0.16);
    last = got;
    last_time = std::min(obs.frame_time_s[0], obs.frame_time_s[1]);
  }
}

TEST(Captured, DroppedStreamIsReopened) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  // camera A's server drops every connection after 3 frames but takes the next one
  MjpegServer a(3, 20, 3, true), b(2, 20, 0, false);
  CapturedVision dut(
      params({a.url(), b.url()}, {{"drain", std::string("never")}, {"reopen_delay_s", 0.05}}),
      {rig, robot});
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(dut.observe().cameras[0].target.visible) << i;
  EXPECT_GE(a.connections(), 2);
}

TEST(Captured, StreamThatStaysDownFailsNamingIt) {
  test::NoSceneRobot robot;
  const CameraRig rig = test::standard_rig();
  auto a = std::make_unique<MjpegServer>(3, 20, 3, false);  // one connection, 3 frames, gone
  MjpegServer b(2, 20, 0, false);
  const std::string url = a->url();
  CapturedVision dut(params({url, b.url()}, {{"drain", std::string("never")},
                                             {"reopen_attempts", std::int64_t{2}},
                                             {"reopen_delay_s", 0.05},
                                             {"timeout_s", 1.0}}),
                     {rig, robot});
  std::string error;
  for (int i = 0; i < 10 && error.empty(); ++i) error = backend_error([&] { dut.observe(); });
  EXPECT_TRUE(std::regex_search(
      error, std::regex("camera A source '" + url +
                        "' \\(stream URL\\): stopped delivering frames after [0-9]+; reopened 2 "
                        "times without success")))
      << error;
}

}  // namespace
}  // namespace calfree
