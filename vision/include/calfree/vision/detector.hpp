// MarkerDetector: finds the white tip marker and the red target in a BGR image (OpenCV).
//
// Per marker: threshold in HSV (a hue band that may wrap past 0 deg, a saturation range, a value
// range), clean the mask (morphological opening removes specks of noise, closing fills pinholes),
// find the 8-connected blobs (outer contours) and take the largest, so a second, smaller red blob
// does not move the target. The sighting's area is the blob's pixel count; its position is
//  - centre: sphere (default; needs the camera model): the centre of a sphere's silhouette
//    fitted to the blob's outline. Outline pixels on the blob's convex hull are kept, except
//    along long straight hull edges: where something in front (the tool rod before the tip
//    marker, the arm across the ball) cuts into the blob, its edge is concave or straight and
//    is left out. The pixels are back-projected to rays r_i; a sphere's silhouette is the cone
//    r . u = cos(alpha), linear in w = u / cos(alpha): r_i . w = 1. RANSAC over 3-point
//    solutions picks the cone most rays lie on (within 0.7 px; so a touching red blob is left
//    out too), least squares refines it on those. The position is the centre of that silhouette
//    ellipse, the point `projected` computes: behind the PA-10 style tool rod the tip marker is
//    found within 0.4 px of it (tests/vision/rendered/agreement_test.cpp). Falls back to the
//    centroid when too few outline points remain or the fit is implausible (its centre farther
//    than its radius from the blob's centroid).
//  - centre: centroid: the mean of the blob's pixel centres (sub-pixel); biased when occluded.
//
// Speed: a table of every BGR colour (built once from OpenCV's own HSV conversion and
// threshold) gives both masks by one lookup per pixel, and the lookups are made on a grid of
// pitch morph_px first: the opening keeps only morph_px x morph_px squares of the mask, the grid
// meets every one of them, so only a box around each marker's grid hits is looked at in full.
// The result is exactly that of thresholding the whole image (tests/vision/detector_test.cpp).
//
// Not found means not visible, never a guessed position: no blob of at least min_area_px, or
// (reject_border) the largest blob touches the image border, where part of the marker is cut
// off and the centroid would be biased, and the sphere fit (centre: sphere, with a camera)
// cannot find its centre inside the image from the rest of the outline. A ball that slips
// part-way past the edge of a narrow view stays in sight that way. A sphere fit whose centre
// lies outside the image, its outline clear of the border (the part near the border hidden, say
// behind the tool), is a ball out of the image too, as the projected cameras say: a sighting
// is always inside its image (vision.hpp).
//
// Config keys (under `detector.` in the sections of `rendered` and `captured`): DetectorConfig's
// members, its defaults theirs (they fit the simulated scenes and a well-lit real red ball and
// white marker): tip.* and target.* the ColourRange members (hue_deg, hue_tol_deg deg; sat_min,
// sat_max, val_min, val_max fractions 0..1, OpenCV's 8-bit HSV scaled by 1/255), morph_px
// (px: opening/closing kernel side, 0 or 1 = off), min_area_px (px), reject_border, centre
// (sphere | centroid). Their docs and ranges: fields() in detector.cpp.
#pragma once

#include <calfree/params.hpp>
#include <calfree/vision.hpp>

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace calfree::vision {

// A box in HSV space. Hue in degrees, 0..360, the band [hue - tol, hue + tol] wrapping around;
// tol >= 180 accepts every hue. Saturation and value 0..1.
struct ColourRange {
  double hue_deg = 0;
  double hue_tol_deg = 180;
  double sat_min = 0, sat_max = 1;
  double val_min = 0, val_max = 1;

  // The keys, their docs starting "`what` marker: ".
  static Fields<ColourRange> fields(const std::string& what);
  // A minimum above its maximum: ConfigError naming the key `prefix`sat_min or val_min.
  void check(const Params& p, const std::string& prefix) const;
};

struct DetectorConfig {
  ColourRange tip{0, 180, 0, 0.25, 0.7, 1};
  ColourRange target{0, 20, 0.5, 1, 0.2, 1};
  int morph_px = 3;
  double min_area_px = 12;
  bool reject_border = true;
  enum class Centre { Sphere, Centroid } centre = Centre::Sphere;

  // The keys, for a section's param::group("detector.", ...).
  static Fields<DetectorConfig> fields();
  // A colour range whose minimum exceeds its maximum: ConfigError naming the key (under
  // `prefix`, where the section's group put the keys).
  void check(const Params& p, const std::string& prefix = "detector.") const;
};

struct ColourTable;  // detector.cpp

class MarkerDetector {
 public:
  explicit MarkerDetector(DetectorConfig config = {});

  // Both markers in one image taken by `camera` (its focal length and principal point; image
  // size must match). Without a camera, centre: sphere falls back to the centroid.
  // Not thread-safe (scratch buffers): one detector per thread.
  CameraView detect(const Image& image, const CameraModel* camera = nullptr);
  // CV_8UC3 (B G R) or CV_8UC4 (B G R A, as the renderer draws it: no conversion needed)
  CameraView detect(const cv::Mat& bgr, const CameraModel* camera = nullptr);
  // One marker, for tests and tools.
  MarkerSighting find(const cv::Mat& bgr, const ColourRange& range,
                      const CameraModel* camera = nullptr);

  // Whether a pixel of this colour (B, G, R) lies in the tip's or the target's range: exactly
  // the masks' test.
  bool matches(const std::array<std::uint8_t, 3>& bgr) const;

  const DetectorConfig& config() const { return config_; }

 private:
  // The marker in `mask`, a part of an image of size `image` starting at `offset` (the mask
  // is cleaned in place). With `window`, nullopt when the blob reaches the part's edge where
  // that is not the image's (it may go on beyond).
  std::optional<MarkerSighting> find_in(cv::Mat& mask, const cv::Point& offset,
                                        const cv::Size& image, const CameraModel* camera,
                                        bool window);
  bool fit_sphere(const std::vector<cv::Point>& contour, const cv::Size& image,
                  const CameraModel& camera, Vec2& centre, double& radius_px);

  DetectorConfig config_;
  // the colour table of the tip's and the target's ranges (exactly their HSV thresholds)
  std::shared_ptr<const ColourTable> table_;
  cv::Mat masks_[2], blob_;
  cv::Mat kernel_;
  std::vector<std::vector<cv::Point>> contours_;
  std::vector<int> hull_;
  std::vector<Vec2> boundary_;
  Eigen::MatrixX3d rays_;
  std::vector<int> inliers_;
};

// An Image (BGR, top row first) viewed as a cv::Mat without copying.
cv::Mat as_mat(const Image& image);
// A copy of a CV_8UC3 mat as an Image.
Image to_image(const cv::Mat& bgr);

}  // namespace calfree::vision
