#include "captured_vision.hpp"

#include <opencv2/videoio.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <mutex>
#include <thread>

namespace calfree {

namespace {
using Clock = std::chrono::steady_clock;

// An image-sequence pattern holds exactly one integer conversion, %d or %0Nd (what OpenCV's
// image-sequence reader understands); anything else would be unsafe to format.
bool valid_pattern(const std::string& p) {
  int conversions = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] != '%') continue;
    std::size_t j = i + 1;
    while (j < p.size() && std::isdigit(static_cast<unsigned char>(p[j]))) ++j;
    if (j >= p.size() || p[j] != 'd') return false;
    ++conversions;
    i = j;
  }
  return conversions == 1;
}
std::string lost_source_text(long frames, int attempts) {
  return "stopped delivering frames after " + std::to_string(frames) + "; reopened " +
         std::to_string(attempts) + " times without success";
}
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

struct CapturedVision::Source {
  enum class Kind { Device, Url, Sequence, File };
  int camera = 0;        // 0 = A, 1 = B
  std::string spec;      // as configured
  std::string location;  // path resolved against the config folder
  Kind kind = Kind::File;
  bool drain = false;
  cv::VideoCapture cap;
  cv::Mat frame;
  double frame_time_s = std::numeric_limits<double>::quiet_NaN();
  long frames = 0;  // frames delivered so far

  // reader: thread (live sources): the reader's newest frame, guarded by m
  std::thread reader;
  std::mutex m;
  std::condition_variable arrived;
  cv::Mat latest;
  double latest_time_s = 0;
  long read = 0;      // frames the reader has read
  long used = 0;      // of those, the one the last observation took
  std::string error;  // why the reader gave up ("" while it runs)
  std::atomic<bool> stop{false};

  bool live() const { return kind == Kind::Device || kind == Kind::Url; }
  const char* kind_name() const {
    switch (kind) {
      case Kind::Device:
        return "camera device";
      case Kind::Url:
        return "stream URL";
      case Kind::Sequence:
        return "image sequence";
      case Kind::File:
        return "video file";
    }
    return "source";
  }
};

Fields<CapturedParameters> CapturedParameters::fields() {
  using P = CapturedParameters;
  using namespace param;
  return list<P>(
      field("sources", &P::sources, "",
            "camera A's and camera B's source: device index, http:// MJPEG URL, image "
            "sequence pattern (frames/a_%06d.png) or video file"),
      field("reopen_attempts", &P::reopen_attempts, "",
            "reopenings of a dropped live source before the run fails", 0, 1000),
      field("reopen_delay_s", &P::reopen_delay_s, "s", "wait before each reopening", 0, 60),
      field("timeout_s", &P::timeout_s, "s", "longest wait to open a URL or for one frame (FFmpeg)",
            0.01, 600),
      one_of("reader", &P::reader, {{"thread", P::Reader::Thread}, {"inline", P::Reader::Inline}},
             "thread: each live source (device, URL) is read on its own thread and an "
             "observation takes the newest frame of each; inline: read when observing "
             "(files and image sequences always are)"),
      one_of("drain", &P::drain,
             {{"auto", P::Drain::Auto}, {"always", P::Drain::Always}, {"never", P::Drain::Never}},
             "reading inline: drop frames the driver buffered before each observation "
             "(auto: devices and URLs, not files or image sequences)"),
      field("drain_wait_s", &P::drain_wait_s, "s", "a grab slower than this delivered a new frame",
            0, 10),
      field("drain_max_frames", &P::drain_max_frames, "", "most frames dropped per observation", 0,
            10000),
      group("detector.", &P::detector, vision::DetectorConfig::fields()));
}

std::array<std::unique_ptr<CapturedVision::Source>, 2> CapturedVision::parse_sources(
    const Params& params, const Parameters& cfg) {
  std::array<std::unique_ptr<Source>, 2> sources;
  const auto& specs = cfg.sources;
  if (specs.size() != 2)
    params.fail("sources", "needs exactly 2 sources (camera A, camera B), got " +
                               std::to_string(specs.size()));
  std::string base;
  if (auto it = params.entries().find("sources"); it != params.entries().end())
    base = it->second.base_dir;
  for (int c = 0; c < 2; ++c) {
    auto s = std::make_unique<Source>();
    s->camera = c;
    s->spec = specs[c];
    if (s->spec.empty()) params.fail("sources", std::string("camera ") + "AB"[c] + ": empty");
    const bool digits = std::all_of(s->spec.begin(), s->spec.end(),
                                    [](unsigned char ch) { return std::isdigit(ch); });
    if (digits)
      s->kind = Source::Kind::Device;
    else if (s->spec.find("://") != std::string::npos)
      s->kind = Source::Kind::Url;
    else if (s->spec.find('%') != std::string::npos) {
      s->kind = Source::Kind::Sequence;
      if (!valid_pattern(s->spec))
        params.fail("sources", std::string("camera ") + "AB"[c] + ": image sequence '" + s->spec +
                                   "' needs exactly one %d or %0Nd (e.g. frames/a_%06d.png)");
    } else
      s->kind = Source::Kind::File;
    s->location = s->spec;
    if (!s->live() && !base.empty() && std::filesystem::path(s->spec).is_relative())
      s->location = (std::filesystem::path(base) / s->spec).lexically_normal().string();
    s->drain = cfg.drain == Parameters::Drain::Always ||
               (cfg.drain == Parameters::Drain::Auto && s->live());
    sources[c] = std::move(s);
  }
  return sources;
}

namespace {
// load<Parameters>, then the detector's checks across keys
CapturedParameters checked(const Params& params) {
  const auto c = load<CapturedParameters>(params);
  c.detector.check(params);
  return c;
}
}  // namespace

void CapturedVision::validate(const Params& params) { parse_sources(params, checked(params)); }

CapturedVision::CapturedVision(const Params& params, const VisionContext& context)
    : Vision(context.rig), rig_(context.rig), cfg_(checked(params)), detector_(cfg_.detector) {
  sources_ = parse_sources(params, cfg_);
  start_ = Clock::now();
  for (auto& s : sources_) open(*s);
  for (auto& s : sources_)
    if (cfg_.reader == Parameters::Reader::Thread && s->live())
      s->reader = std::thread([this, p = s.get()] { read_continuously(*p); });
}

// A reader blocked in a read returns within a frame, or timeout_s when the source stalls.
CapturedVision::~CapturedVision() {
  for (auto& s : sources_) s->stop = true;
  for (auto& s : sources_)
    if (s->reader.joinable()) s->reader.join();
}

double CapturedVision::now_s() const { return seconds_since(start_); }

void CapturedVision::fail(const Source& s, const std::string& what) const {
  throw BackendError(std::string("vision 'captured': camera ") + "AB"[s.camera] + " source '" +
                     s.spec + "' (" + s.kind_name() + "): " + what);
}

void CapturedVision::open(Source& s) {
  s.cap.release();
  const int ms = static_cast<int>(cfg_.timeout_s * 1000);
  const CameraModel& cam = rig_.cameras[s.camera];
  bool ok = false;
  switch (s.kind) {
    case Source::Kind::Device:
      ok = s.cap.open(std::stoi(s.spec), cv::CAP_ANY,
                      {cv::CAP_PROP_FRAME_WIDTH, cam.width, cv::CAP_PROP_FRAME_HEIGHT, cam.height});
      if (ok) s.cap.set(cv::CAP_PROP_BUFFERSIZE, 1);  // fewer stale frames where supported
      break;
    case Source::Kind::Url:
      ok = s.cap.open(s.location, cv::CAP_FFMPEG,
                      {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, ms});
      break;
    case Source::Kind::Sequence: {
      char first[4096];
      bool any = false;  // OpenCV looks for the first index in 0..; say which files are missing
      for (int i = 0; i < 1000 && !any; ++i) {
        std::snprintf(first, sizeof first, s.location.c_str(), i);
        any = std::filesystem::exists(first);
      }
      if (!any) fail(s, "cannot open: no file matches the pattern (indices 0 to 999)");
      ok = s.cap.open(s.location, cv::CAP_IMAGES);
      break;
    }
    case Source::Kind::File:
      if (!std::filesystem::exists(s.location)) fail(s, "cannot open: no such file");
      ok = s.cap.open(s.location, cv::CAP_ANY);
      break;
  }
  if (!ok || !s.cap.isOpened()) fail(s, "cannot open");
}

bool CapturedVision::grab(Source& s) {
  if (!s.drain) return s.cap.grab();
  // drop what the driver buffered: buffered frames come back at once, a fresh one makes us wait
  const auto t0 = Clock::now();
  for (int i = 0;; ++i) {
    const auto t = Clock::now();
    if (!s.cap.grab()) return false;
    if (seconds_since(t) >= cfg_.drain_wait_s || i >= cfg_.drain_max_frames ||
        seconds_since(t0) >= cfg_.timeout_s)
      return true;
  }
}

bool CapturedVision::read_reopening(Source& s, cv::Mat& frame) {
  bool ok = grab(s) && s.cap.retrieve(frame) && !frame.empty();
  for (int attempt = 1; !ok && s.live() && attempt <= cfg_.reopen_attempts && !s.stop; ++attempt) {
    std::this_thread::sleep_for(std::chrono::duration<double>(cfg_.reopen_delay_s));
    try {
      open(s);
    } catch (const BackendError&) {
      continue;
    }
    ok = grab(s) && s.cap.retrieve(frame) && !frame.empty();
  }
  return ok;
}

std::string CapturedVision::bad_frame(const Source& s, const cv::Mat& frame) const {
  const CameraModel& cam = rig_.cameras[s.camera];
  if (frame.type() != CV_8UC3) return "delivers frames that are not 8-bit colour";
  if (frame.cols != cam.width || frame.rows != cam.height)
    return "delivers " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
           " frames but camera " + "AB"[s.camera] + " is " + std::to_string(cam.width) + "x" +
           std::to_string(cam.height) + " in the cameras section";
  return "";
}

void CapturedVision::read_continuously(Source& s) {
  std::string error;
  try {
    while (!s.stop && error.empty()) {
      cv::Mat frame;  // a new buffer each time: the observation may still hold the last one
      const auto t = Clock::now();
      if (!read_reopening(s, frame)) {
        if (!s.stop) error = lost_source_text(s.read, cfg_.reopen_attempts);
        break;
      }
      // a frame that came back at once was buffered (sent before we asked): an observation
      // after a move must not take it, it may show the arm before the move
      const bool fresh = seconds_since(t) >= cfg_.drain_wait_s;
      error = bad_frame(s, frame);
      if (!error.empty()) break;
      const std::lock_guard lock(s.m);
      ++s.read;
      if (!fresh) continue;
      s.latest = frame;
      s.latest_time_s = now_s();
      s.arrived.notify_all();
    }
  } catch (const std::exception& e) {
    error = e.what();  // OpenCV's own failures
  }
  const std::lock_guard lock(s.m);
  s.error = error.empty() && !s.stop ? "reader stopped" : error;
  s.arrived.notify_all();
}

Observation CapturedVision::do_observe() {
  // threaded sources: from each, a fresh frame that arrived after this call began (the scene as
  // it is now, after whatever move came before), then the newest of each
  const double asked = now_s();
  for (auto& sp : sources_) {
    Source& s = *sp;
    if (!s.reader.joinable()) continue;
    std::unique_lock lock(s.m);
    const auto deadline = Clock::now() + std::chrono::duration<double>(cfg_.timeout_s);
    if (!s.arrived.wait_until(lock, deadline,
                              [&] { return s.latest_time_s >= asked || !s.error.empty(); }))
      fail(s, "no new frame within timeout_s (" + std::to_string(cfg_.timeout_s) + " s) after " +
                  std::to_string(s.read));
    if (!s.error.empty()) fail(s, s.error);
  }
  for (auto& sp : sources_) {
    Source& s = *sp;
    if (s.reader.joinable()) {
      const std::lock_guard lock(s.m);
      s.frame = s.latest;
      s.frame_time_s = s.latest_time_s;
      s.frames = s.read;
      continue;
    }
    // inline
    if (!read_reopening(s, s.frame)) {
      if (!s.live())
        fail(s, "no more frames after " + std::to_string(s.frames) + " (end of the recording)");
      fail(s, lost_source_text(s.frames, cfg_.reopen_attempts));
    }
    if (const std::string bad = bad_frame(s, s.frame); !bad.empty()) fail(s, bad);
    s.frame_time_s = now_s();
    ++s.frames;
  }
  Observation obs;
  obs.time_s = now_s();
  for (int c = 0; c < 2; ++c) {
    obs.cameras[c] = detector_.detect(sources_[c]->frame, &rig_.cameras[c]);
    obs.frame_time_s[c] = sources_[c]->frame_time_s;
    images_[c] = vision::to_image(sources_[c]->frame);
  }
  have_images_ = true;
  return obs;
}

bool CapturedVision::last_images(std::array<Image, 2>& out) const {
  if (!have_images_) return false;
  out = images_;
  return true;
}

}  // namespace calfree
