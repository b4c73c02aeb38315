#include "captured_vision.hpp"

#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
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
  long frames = 0;  // frames delivered so far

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

Schema CapturedVision::schema() {
  Schema s = {
      param::texts("sources", {"0", "1"},
                   "camera A's and camera B's source: device index, http:// MJPEG URL, image "
                   "sequence pattern (frames/a_%06d.png) or video file"),
      param::integer("reopen_attempts", 3, "",
                     "reopenings of a dropped live source before the run fails", 0, 1000),
      param::number("reopen_delay_s", 0.5, "s", "wait before each reopening", 0, 60),
      param::number("timeout_s", 5, "s", "longest wait to open a URL or for one frame (FFmpeg)",
                    0.01, 600),
      param::text("drain", "auto",
                  "drop frames the driver buffered before each observation (auto: devices and "
                  "URLs, not files or image sequences)",
                  {"auto", "always", "never"}),
      param::number("drain_wait_s", 0.004, "s", "a grab slower than this delivered a new frame", 0,
                    10),
      param::integer("drain_max_frames", 30, "", "most frames dropped per observation", 0, 10000),
  };
  for (auto& spec : vision::DetectorConfig::schema("detector.")) s.push_back(std::move(spec));
  return s;
}

CapturedVision::CapturedVision(const Params& params, const VisionContext& context)
    : rig_(context.rig),
      detector_(vision::DetectorConfig::from_params(params, "detector.")),
      reopen_attempts_(static_cast<int>(params.integer("reopen_attempts"))),
      reopen_delay_s_(params.number("reopen_delay_s")),
      timeout_s_(params.number("timeout_s")),
      drain_wait_s_(params.number("drain_wait_s")),
      drain_max_frames_(static_cast<int>(params.integer("drain_max_frames"))),
      drain_(params.text("drain")) {
  const auto& specs = params.texts("sources");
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
    s->drain = drain_ == "always" || (drain_ == "auto" && s->live());
    sources_[c] = std::move(s);
  }
  start_ = Clock::now();
  for (auto& s : sources_) open(*s);
}

CapturedVision::~CapturedVision() = default;

void CapturedVision::fail(const Source& s, const std::string& what) const {
  throw BackendError(std::string("vision 'captured': camera ") + "AB"[s.camera] + " source '" +
                     s.spec + "' (" + s.kind_name() + "): " + what);
}

void CapturedVision::open(Source& s) {
  s.cap.release();
  const int ms = static_cast<int>(timeout_s_ * 1000);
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
    if (seconds_since(t) >= drain_wait_s_ || i >= drain_max_frames_ ||
        seconds_since(t0) >= timeout_s_)
      return true;
  }
}

Observation CapturedVision::observe() {
  for (auto& sp : sources_) {
    Source& s = *sp;
    bool ok = grab(s) && s.cap.retrieve(s.frame) && !s.frame.empty();
    if (!ok && !s.live())
      fail(s, "no more frames after " + std::to_string(s.frames) + " (end of the recording)");
    for (int attempt = 1; !ok && attempt <= reopen_attempts_; ++attempt) {
      std::this_thread::sleep_for(std::chrono::duration<double>(reopen_delay_s_));
      try {
        open(s);
      } catch (const BackendError&) {
        continue;
      }
      ok = grab(s) && s.cap.retrieve(s.frame) && !s.frame.empty();
    }
    if (!ok)
      fail(s, "stopped delivering frames after " + std::to_string(s.frames) + "; reopened " +
                  std::to_string(reopen_attempts_) + " times without success");
    const CameraModel& cam = rig_.cameras[s.camera];
    if (s.frame.type() != CV_8UC3) fail(s, "delivers frames that are not 8-bit colour");
    if (s.frame.cols != cam.width || s.frame.rows != cam.height)
      fail(s, "delivers " + std::to_string(s.frame.cols) + "x" + std::to_string(s.frame.rows) +
                  " frames but camera " + "AB"[s.camera] + " is " + std::to_string(cam.width) +
                  "x" + std::to_string(cam.height) + " in the cameras section");
    ++s.frames;
  }
  Observation obs;
  obs.time_s = seconds_since(start_);
  for (int c = 0; c < 2; ++c) {
    obs.cameras[c] = detector_.detect(sources_[c]->frame, &rig_.cameras[c]);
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
