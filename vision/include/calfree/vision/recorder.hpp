// Recorder: writes both camera streams of a run, for people to look at and for replay through
// the `captured` backend (whose `sources` take exactly these paths).
//
//   Png:   DIR/a_000000.png, DIR/a_000001.png, ... and DIR/b_%06d.png: lossless, so a replay
//          gives detections identical to the live run.
//   Video: DIR/a.avi and DIR/b.avi, Motion-JPEG (OpenCV's own MJPEG writer, quality 95): small,
//          and a replay stays within 1 px of the live detections.
//
// Backends without images (projected) have nothing to record: write() returns false and logs
// that once.
#pragma once

#include <calfree/vision.hpp>

#include <array>
#include <filesystem>
#include <memory>
#include <string>

namespace calfree::vision {

enum class RecordFormat { Png, Video };

class Recorder {
 public:
  // Creates `dir` (and parents). Video files open at the first frame (their size comes from
  // it). Throws BackendError when `dir` cannot be created.
  explicit Recorder(std::filesystem::path dir, RecordFormat format = RecordFormat::Png,
                    double fps = 10);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Writes the images behind the vision's last observation as the next frame. Returns false
  // when the backend has no images. Throws BackendError when a file cannot be written.
  bool write(const Vision& vision);
  // Writes one frame of each camera.
  void write(const std::array<Image, 2>& images);

  // Frames written so far (per camera).
  int frames() const { return frames_; }
  // Where camera `cam`'s stream goes: the PNG pattern (".../a_%06d.png") or the video file; give
  // these to `captured` as `sources` to replay the run.
  std::string source(int cam) const;
  const std::filesystem::path& dir() const { return dir_; }
  RecordFormat format() const { return format_; }

 private:
  struct Writers;
  std::filesystem::path dir_;
  RecordFormat format_;
  double fps_;
  int frames_ = 0;
  bool warned_ = false;
  std::unique_ptr<Writers> writers_;
};

}  // namespace calfree::vision
