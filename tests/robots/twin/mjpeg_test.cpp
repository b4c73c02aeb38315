// The MJPEG server with synthetic frames, read back by OpenCV's FFmpeg backend the way the
// captured vision backend reads network cameras.
#include <calfree/twin/mjpeg_server.hpp>

#include <gtest/gtest.h>
#include <httplib.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <thread>

namespace calfree::twin {
namespace {

// Camera 0 is red, camera 1 blue, each with a white dot that moves frame by frame.
cv::Mat synthetic(int index, int frame) {
  cv::Mat img(240, 320, CV_8UC3, index == 0 ? cv::Scalar(30, 30, 200) : cv::Scalar(200, 30, 30));
  cv::circle(img, {40 + (frame * 7) % 240, 120}, 12, cv::Scalar(255, 255, 255), cv::FILLED);
  return img;
}

MjpegServer::FrameSource source(std::atomic<int>& frames) {
  return [&frames](int index) {
    if (index == 0) ++frames;
    return synthetic(index, frames.load());
  };
}

TEST(TwinMjpeg, BindsToLoopbackByDefault) {
  std::atomic<int> frames{0};
  MjpegServer server(source(frames));
  EXPECT_EQ(server.host(), "127.0.0.1");
  EXPECT_GT(server.port(), 0);
  EXPECT_EQ(server.stream_url(1),
            "http://127.0.0.1:" + std::to_string(server.port()) + "/camera/1.mjpg");
}

TEST(TwinMjpeg, VideoCaptureReadsBothStreams) {
  std::atomic<int> frames{0};
  MjpegOptions o;
  o.fps = 50;
  MjpegServer server(source(frames), o);
  for (int cam = 0; cam < 2; ++cam) {
    cv::VideoCapture cap(server.stream_url(cam), cv::CAP_FFMPEG);
    ASSERT_TRUE(cap.isOpened()) << server.stream_url(cam);
    cv::Mat a, b;
    ASSERT_TRUE(cap.read(a));
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(cap.read(b));
    ASSERT_EQ(a.size(), cv::Size(320, 240));
    ASSERT_EQ(a.type(), CV_8UC3);
    const cv::Scalar m = cv::mean(a);  // BGR
    if (cam == 0)
      EXPECT_GT(m[2], m[0] + 100) << "camera 0 should be red";
    else
      EXPECT_GT(m[0], m[2] + 100) << "camera 1 should be blue";
    EXPECT_GT(cv::norm(a, b, cv::NORM_L1), 0.0) << "the stream should move on";
  }
  EXPECT_GT(server.frames_sent(), 0u);
}

TEST(TwinMjpeg, SnapshotTargetAndErrors) {
  std::atomic<int> frames{0};
  Vec3 target = Vec3::Zero();
  MjpegServer server(source(frames), {}, [&](const Vec3& p) {
    target = p;
    return p.z() > 0;
  });
  httplib::Client client("127.0.0.1", server.port());
  auto res = client.Get("/camera/1.jpg");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/jpeg");
  const std::vector<std::uint8_t> bytes(res->body.begin(), res->body.end());
  const cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
  EXPECT_EQ(img.size(), cv::Size(320, 240));

  res = client.Get("/camera/7.mjpg");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);

  res = client.Post("/target?x=700&y=-20.5&z=600", "", "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_TRUE(target.isApprox(Vec3(700, -20.5, 600)));
  res = client.Post("/target?x=700&y=0&z=-1", "", "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 422);
  res = client.Post("/target?x=1", "", "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
}

// GET /truth answers the source's JSON to loopback clients, 404 where there is none.
TEST(TwinMjpeg, ServesTheTruthToLoopbackClients) {
  std::atomic<int> frames{0};
  MjpegServer server(source(frames), {}, {}, [] { return std::string(R"({"time_s": 1.5})"); });
  EXPECT_EQ(server.truth_url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/truth");
  httplib::Client client("127.0.0.1", server.port());
  auto res = client.Get("/truth");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->body, R"({"time_s": 1.5})");
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");

  MjpegServer none(source(frames));
  httplib::Client other("127.0.0.1", none.port());
  res = other.Get("/truth");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
}

// The truth is the simulation's oracle: a client from the network gets 403, even where the
// server is bound to every address (its cameras may be meant for another machine).
TEST(TwinMjpeg, RefusesTheTruthToClientsOffLoopback) {
  // an address of this machine that is not loopback, if it has one
  std::string ip;
  if (FILE* f = ::popen("hostname -I 2>/dev/null", "r")) {
    char buf[256] = {};
    if (std::fgets(buf, sizeof buf, f)) ip = std::string(buf).substr(0, std::string(buf).find(' '));
    ::pclose(f);
  }
  if (ip.empty() || ip.find('.') == std::string::npos || ip.rfind("127.", 0) == 0)
    GTEST_SKIP() << "no IPv4 address off loopback on this machine";
  std::atomic<int> frames{0};
  MjpegOptions o;
  o.host = "0.0.0.0";
  MjpegServer server(source(frames), o, {}, [] { return std::string("{}"); });
  httplib::Client client(ip, server.port());
  auto res = client.Get("/truth");
  ASSERT_TRUE(res) << "GET http://" << ip << ":" << server.port() << "/truth";
  EXPECT_EQ(res->status, 403);
  EXPECT_NE(res->body.find("loopback"), std::string::npos) << res->body;
  httplib::Client local("127.0.0.1", server.port());
  res = local.Get("/truth");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
}

// A camera's latency: a frame is published latency_s after its image was taken, so a round
// asked for now is served no sooner.
TEST(TwinMjpeg, PublishesFramesAfterTheirLatency) {
  std::atomic<int> frames{0};
  MjpegOptions o;
  o.fps = 50;
  o.latency_s = 0.25;
  o.jitter_s = 0.05;
  MjpegServer server(source(frames), o);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(server.wait_fresh_frames(5.0));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited, 0.25);
  EXPECT_LT(waited, 2.0);
  // the frames keep coming at the camera's rate behind the latency
  const auto produced = server.frames_produced();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GT(server.frames_produced(), produced + 8);  // 15 rounds of 2 at 50 fps, loosely
}

TEST(TwinMjpeg, StopsWithAClientStillStreaming) {
  std::atomic<int> frames{0};
  auto server = std::make_unique<MjpegServer>(source(frames));
  cv::VideoCapture cap(server->stream_url(0), cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened());
  cv::Mat img;
  ASSERT_TRUE(cap.read(img));
  // stopping must not wait for the client: bounded, in a thread the test can give up on (a
  // hang aborts the test program with the reason; ctest's timeout would be far later)
  std::promise<void> stopped;
  auto done = stopped.get_future();
  const auto t0 = std::chrono::steady_clock::now();
  std::thread stopper([&] {
    server.reset();
    stopped.set_value();
  });
  if (done.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    std::fprintf(stderr, "TwinMjpeg: stopping the server hung with a client streaming\n");
    std::abort();
  }
  stopper.join();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5);
  // the server is gone: no frame is made any more, and the client's stream ends
  const int made = frames.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(frames.load(), made);
  int more = 0;
  while (more < 1000 && cap.read(img)) ++more;  // what was in flight, then the end
  EXPECT_LT(more, 1000) << "the stream goes on after the server stopped";
}

}  // namespace
}  // namespace calfree::twin
