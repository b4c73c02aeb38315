// captured: two real cameras (or recordings of them) through OpenCV's VideoCapture, with the
// same MarkerDetector as `rendered`.
//
// Each of the two sources (camera A, camera B) is one of
//   - a device index, "0": a V4L2 camera (asked for the rig's resolution),
//   - a URL, "http://host:port/stream": an MJPEG stream over HTTP as IP cameras serve (FFmpeg),
//   - an image-sequence pattern, "frames/a_%06d.png" (printf style, first index found from 0),
//   - a video file, "run.avi".
// Relative paths resolve against the folder of the config file.
//
// Fresh frames: with `reader: thread` (the default) each live source (device, URL) is read on a
// thread of its own as fast as the camera delivers, keeping the newest fresh frame (one whose
// read had to wait at least drain_wait_s: not one the driver or the network had buffered) and
// when it came. An observation waits until both cameras have a fresh frame that came after the
// observation was asked for (at most timeout_s), so it never shows the scene before a move that
// ended before it; then it takes the newest of each. Both cameras are waited for at once: the
// loop runs at the cameras' frame rate, and Observation::frame_time_s says when each frame came
// (their difference is the pair's skew).
// With `reader: inline` an observation reads the sources itself, one after the other, first
// draining what the driver buffered (grabs until a grab had to wait at least drain_wait_s for
// the camera, at most drain_max_frames). Files and image sequences are read inline, one frame
// per observation, so a recording replays frame by frame.
//
// Failures: a source that cannot be opened, or that delivers frames of another size than its
// camera in the rig, gives a BackendError naming the source. A live source that stops
// delivering is reopened up to reopen_attempts times (reopen_delay_s apart) before the
// BackendError; a file or sequence that ends gives one at once. time_s is seconds since the
// sources were opened.
//
// Config keys of `vision: {plugin: captured, ...}` (the cameras come from the `cameras` section):
// the members of CapturedParameters below, each key the member's name (detector.* the
// DetectorConfig's, vision/detector.hpp), its default the member's initializer; their units,
// ranges and docs are CapturedParameters::fields() (captured_vision.cpp), from which the schema
// and docs/config.md come.
#pragma once

#include <calfree/params.hpp>
#include <calfree/vision.hpp>
#include <calfree/vision/detector.hpp>

#include <opencv2/core.hpp>

#include <array>
#include <chrono>
#include <memory>
#include <string>

namespace calfree {

struct CapturedParameters {
  std::vector<std::string> sources{"0", "1"};  // camera A's and camera B's source, as above
  int reopen_attempts = 3;                     // of a dropped live source before the run fails
  double reopen_delay_s = 0.5;                 // s, wait before each reopening
  double timeout_s = 5;                        // s, longest wait to open a URL or for one frame
  enum class Reader { Thread, Inline } reader = Reader::Thread;  // how live sources are read
  enum class Drain { Auto, Always, Never } drain = Drain::Auto;  // reading inline, auto: live
  double drain_wait_s = 0.004;  // s, a grab (or a reader's read) slower delivered a new frame
  int drain_max_frames = 30;    // most frames dropped per observation
  vision::DetectorConfig detector;
  static Fields<CapturedParameters> fields();
};

class CapturedVision final : public Vision {
 public:
  using Parameters = CapturedParameters;
  // The detector's colour bands and `sources` (two, each a device, URL, file or image sequence
  // with one %d); opens nothing (calfree check).
  static void validate(const Params& params);
  // Opens both sources. ConfigError for a malformed `sources`, BackendError for a source that
  // cannot be opened.
  CapturedVision(const Params& params, const VisionContext& context);
  ~CapturedVision() override;

  bool last_images(std::array<Image, 2>& out) const override;

 protected:
  Observation do_observe() override;

 private:
  struct Source;
  // Both sources, checked, not opened.
  static std::array<std::unique_ptr<Source>, 2> parse_sources(const Params& params,
                                                              const Parameters& cfg);
  void open(Source& s);
  bool grab(Source& s);
  // A frame of `s`, reopening a dropped live source (reopen_attempts); false when it gave up.
  bool read_reopening(Source& s, cv::Mat& frame);
  // What is wrong with a frame of `s` (not 8-bit colour, another size than its camera), or "".
  std::string bad_frame(const Source& s, const cv::Mat& frame) const;
  void read_continuously(Source& s);  // a live source's reader thread
  void fail(const Source& s, const std::string& what) const;
  double now_s() const;

  CameraRig rig_;
  Parameters cfg_;
  vision::MarkerDetector detector_;
  std::array<std::unique_ptr<Source>, 2> sources_;
  std::chrono::steady_clock::time_point start_;
  std::array<Image, 2> images_;
  bool have_images_ = false;
};

}  // namespace calfree
