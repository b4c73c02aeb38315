#include <calfree/twin/mjpeg_server.hpp>

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <deque>
#include <random>

namespace calfree::twin {
namespace {

constexpr const char* kBoundary = "calfreeframe";

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

}  // namespace

MjpegServer::MjpegServer(FrameSource source, MjpegOptions options, TargetHandler target,
                         TruthSource truth)
    : source_(std::move(source)),
      opt_(std::move(options)),
      target_(std::move(target)),
      truth_(std::move(truth)),
      server_(std::make_unique<httplib::Server>()),
      slots_(static_cast<std::size_t>(std::max(opt_.cameras, 0))) {
  if (opt_.cameras < 1) throw std::invalid_argument("mjpeg: cameras must be at least 1");
  if (!(opt_.fps > 0)) throw std::invalid_argument("mjpeg: fps must be positive");
  if (!(opt_.latency_s >= 0) || !(opt_.jitter_s >= 0))
    throw std::invalid_argument("mjpeg: latency_s and jitter_s must be 0 or more");
  auto& svr = *server_;
  svr.set_tcp_nodelay(true);  // small answers (/truth) at once, not after a delayed ACK (40 ms)

  svr.Get(R"(/camera/(\d+)\.mjpg)", [this](const httplib::Request& req, httplib::Response& res) {
    const int index = std::stoi(req.matches[1]);
    if (index >= opt_.cameras) {
      res.status = 404;
      return;
    }
    auto last = std::make_shared<std::uint64_t>(0);
    res.set_header("Cache-Control", "no-cache, no-store");
    res.set_chunked_content_provider(
        std::string("multipart/x-mixed-replace; boundary=") + kBoundary,
        [this, index, last](std::size_t, httplib::DataSink& sink) {
          const auto jpeg = wait_frame(index, *last);
          if (!jpeg) {
            sink.done();
            return false;
          }
          const std::string head =
              std::string("--") + kBoundary +
              "\r\nContent-Type: image/jpeg\r\nContent-Length: " + std::to_string(jpeg->size()) +
              "\r\n\r\n";
          if (!sink.write(head.data(), head.size()) ||
              !sink.write(reinterpret_cast<const char*>(jpeg->data()), jpeg->size()) ||
              !sink.write("\r\n", 2))
            return false;  // the client went away
          ++sent_;
          return true;
        });
  });
  svr.Get(R"(/camera/(\d+)\.jpg)", [this](const httplib::Request& req, httplib::Response& res) {
    const int index = std::stoi(req.matches[1]);
    if (index >= opt_.cameras) {
      res.status = 404;
      return;
    }
    std::uint64_t after = 0;
    const auto jpeg = wait_frame(index, after);
    if (!jpeg) {
      res.status = 503;
      return;
    }
    res.set_content(reinterpret_cast<const char*>(jpeg->data()), jpeg->size(), "image/jpeg");
    ++sent_;
  });
  svr.Post("/target", [this](const httplib::Request& req, httplib::Response& res) {
    if (!target_) {
      res.status = 404;
      res.set_content("no target handler\n", "text/plain");
      return;
    }
    Vec3 p;
    const char* keys[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      if (!req.has_param(keys[i])) {
        res.status = 400;
        res.set_content("need x, y and z in mm\n", "text/plain");
        return;
      }
      try {
        p[i] = std::stod(req.get_param_value(keys[i]));
      } catch (const std::exception&) {
        p[i] = NAN;
      }
    }
    if (!p.allFinite() || !target_(p)) {
      res.status = 422;
      res.set_content("target refused\n", "text/plain");
      return;
    }
    res.set_content("ok\n", "text/plain");
  });
  svr.Get("/truth", [this](const httplib::Request& req, httplib::Response& res) {
    if (!truth_) {
      res.status = 404;
      res.set_content("no ground truth here\n", "text/plain");
      return;
    }
    // the truth is the simulation's oracle: for tests and reports on this machine, never for a
    // controller elsewhere on the network
    if (!is_loopback(req.remote_addr)) {
      res.status = 403;
      res.set_content("the ground truth is served to loopback clients only\n", "text/plain");
      return;
    }
    res.set_header("Cache-Control", "no-cache, no-store");
    res.set_content(truth_(), "application/json");
  });
  svr.Get("/", [this](const httplib::Request&, httplib::Response& res) {
    std::string s = "calfree twin cameras\n";
    for (int i = 0; i < opt_.cameras; ++i) s += stream_url(i) + "\n";
    if (truth_) s += truth_url() + " (loopback clients only)\n";
    res.set_content(s, "text/plain");
  });

  port_ = opt_.port == 0 ? svr.bind_to_any_port(opt_.host)
                         : (svr.bind_to_port(opt_.host, opt_.port) ? opt_.port : -1);
  if (port_ <= 0)
    throw BackendError("mjpeg: cannot bind " + opt_.host + ":" + std::to_string(opt_.port));
  if (is_loopback(opt_.host))
    spdlog::info("twin: cameras on http://{}:{}/camera/N.mjpg (loopback only)", opt_.host, port_);
  else
    spdlog::warn(
        "twin: cameras on http://{}:{}/camera/N.mjpg: NOT loopback, reachable from the "
        "network",
        opt_.host, port_);
  producer_ = std::jthread([this](std::stop_token st) { produce(st); });
  listener_ = std::jthread([this](std::stop_token) { server_->listen_after_bind(); });
  // httplib's stop() does nothing before listen has begun: wait for it, so stop() always works
  for (int i = 0; i < 5000 && !server_->is_running(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

MjpegServer::~MjpegServer() { stop(); }

void MjpegServer::stop() {
  if (stopping_.exchange(true)) return;
  { std::lock_guard lock(mu_); }
  cv_.notify_all();
  server_->stop();
  if (listener_.joinable()) listener_.join();
  producer_.request_stop();
  if (producer_.joinable()) producer_.join();
}

std::string MjpegServer::stream_url(int index) const {
  return "http://" + opt_.host + ":" + std::to_string(port_) + "/camera/" + std::to_string(index) +
         ".mjpg";
}

std::string MjpegServer::truth_url() const {
  return "http://" + opt_.host + ":" + std::to_string(port_) + "/truth";
}

std::string MjpegServer::snapshot_url(int index) const {
  return "http://" + opt_.host + ":" + std::to_string(port_) + "/camera/" + std::to_string(index) +
         ".jpg";
}

void MjpegServer::produce(std::stop_token st) {
  using clock = std::chrono::steady_clock;
  using Round = std::vector<std::shared_ptr<const std::vector<std::uint8_t>>>;
  const auto period =
      std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(1.0 / opt_.fps));
  auto next = clock::now();
  const std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, std::clamp(opt_.jpeg_quality, 0, 100)};
  std::mt19937_64 rng(opt_.seed);
  std::uniform_real_distribution<double> jitter(0.0, opt_.jitter_s);
  std::deque<std::pair<clock::time_point, Round>> in_flight;  // taken, not yet published
  clock::time_point last_due{};
  while (!st.stop_requested() && !stopping_) {
    if (clock::now() >= next) {
      {
        std::lock_guard lock(mu_);
        ++rounds_started_;
      }
      const auto taken = clock::now();
      Round round(static_cast<std::size_t>(opt_.cameras));
      for (int i = 0; i < opt_.cameras; ++i) {
        cv::Mat img;
        try {
          img = source_(i);
        } catch (const std::exception& e) {
          spdlog::error("twin: camera {} frame source failed: {}", i, e.what());
        }
        if (img.empty()) continue;
        auto jpeg = std::make_shared<std::vector<std::uint8_t>>();
        if (cv::imencode(".jpg", img, *jpeg, params)) round[static_cast<std::size_t>(i)] = jpeg;
      }
      // in the order taken, even when the jitter would swap two
      auto due = taken + std::chrono::duration_cast<clock::duration>(
                             std::chrono::duration<double>(opt_.latency_s + jitter(rng)));
      due = std::max(due, last_due);
      last_due = due;
      in_flight.emplace_back(due, std::move(round));
      next += period;
      if (next < clock::now()) next = clock::now();  // a slow source: do not try to catch up
    }
    while (!in_flight.empty() && in_flight.front().first <= clock::now()) {
      publish(in_flight.front().second);
      in_flight.pop_front();
    }
    const auto wake = in_flight.empty() ? next : std::min(next, in_flight.front().first);
    std::this_thread::sleep_until(wake);
  }
}

void MjpegServer::publish(std::vector<std::shared_ptr<const std::vector<std::uint8_t>>>& round) {
  {
    std::lock_guard lock(mu_);
    for (std::size_t i = 0; i < round.size(); ++i) {
      if (!round[i]) continue;
      slots_[i].jpeg = std::move(round[i]);
      ++slots_[i].serial;
      ++produced_;
    }
    ++rounds_done_;
  }
  cv_.notify_all();
}

bool MjpegServer::wait_fresh_frames(double timeout_s) {
  std::unique_lock lock(mu_);
  // a round under way may have begun before the call: the one after it is fresh
  const std::uint64_t want = rounds_started_ + 1;
  const bool done = cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                 [&] { return stopping_ || rounds_done_ >= want; });
  return done && !stopping_;
}

std::shared_ptr<const std::vector<std::uint8_t>> MjpegServer::wait_frame(int index,
                                                                         std::uint64_t& after) {
  std::unique_lock lock(mu_);
  Slot& s = slots_[static_cast<std::size_t>(index)];
  while (!stopping_ && s.serial <= after) cv_.wait_for(lock, std::chrono::milliseconds(200));
  if (stopping_) return nullptr;
  after = s.serial;
  return s.jpeg;
}

}  // namespace calfree::twin
