#include <calfree/vision/detector.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace calfree::vision {

namespace {

void range_schema(Schema& s, const std::string& p, const char* what, const ColourRange& d) {
  const std::string m = std::string(what) + " marker: ";
  s.push_back(param::number(p + "hue_deg", d.hue_deg, "deg", m + "centre of the hue band", 0, 360));
  s.push_back(param::number(p + "hue_tol_deg", d.hue_tol_deg, "deg",
                            m + "half width of the hue band (180: any hue)", 0, 180));
  s.push_back(param::number(p + "sat_min", d.sat_min, "", m + "lowest saturation, 0..1", 0, 1));
  s.push_back(param::number(p + "sat_max", d.sat_max, "", m + "highest saturation, 0..1", 0, 1));
  s.push_back(
      param::number(p + "val_min", d.val_min, "", m + "lowest value (brightness), 0..1", 0, 1));
  s.push_back(
      param::number(p + "val_max", d.val_max, "", m + "highest value (brightness), 0..1", 0, 1));
}

ColourRange read_range(const Params& p, const std::string& pre) {
  ColourRange r;
  r.hue_deg = p.number(pre + "hue_deg");
  r.hue_tol_deg = p.number(pre + "hue_tol_deg");
  r.sat_min = p.number(pre + "sat_min");
  r.sat_max = p.number(pre + "sat_max");
  r.val_min = p.number(pre + "val_min");
  r.val_max = p.number(pre + "val_max");
  if (r.sat_min > r.sat_max) p.fail(pre + "sat_min", "is above " + pre + "sat_max");
  if (r.val_min > r.val_max) p.fail(pre + "val_min", "is above " + pre + "val_max");
  return r;
}

}  // namespace

Schema DetectorConfig::schema(const std::string& prefix) {
  const DetectorConfig d;
  Schema s;
  range_schema(s, prefix + "tip.", "white tip", d.tip);
  range_schema(s, prefix + "target.", "red target", d.target);
  s.push_back(param::integer(prefix + "morph_px", d.morph_px, "px",
                             "side of the opening/closing kernel that cleans noise (0 or 1: off)",
                             0, 31));
  s.push_back(param::number(prefix + "min_area_px", d.min_area_px, "px",
                            "smallest blob taken for a marker; smaller means not visible", 1));
  s.push_back(param::flag(prefix + "reject_border", d.reject_border,
                          "a blob touching the image border is not visible (it is cut off)"));
  s.push_back(param::text(prefix + "centre", "sphere",
                          "marker position: sphere (silhouette fit, robust to partial occlusion) "
                          "or centroid (mean of the blob's pixels)",
                          {"sphere", "centroid"}));
  return s;
}

DetectorConfig DetectorConfig::from_params(const Params& p, const std::string& prefix) {
  DetectorConfig c;
  c.tip = read_range(p, prefix + "tip.");
  c.target = read_range(p, prefix + "target.");
  c.morph_px = static_cast<int>(p.integer(prefix + "morph_px"));
  c.min_area_px = p.number(prefix + "min_area_px");
  c.reject_border = p.flag(prefix + "reject_border");
  c.centre = p.text(prefix + "centre") == "centroid" ? Centre::Centroid : Centre::Sphere;
  return c;
}

cv::Mat as_mat(const Image& image) {
  return cv::Mat(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
}

Image to_image(const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3);
  Image out;
  out.width = bgr.cols;
  out.height = bgr.rows;
  out.bgr.resize(bgr.total() * 3);
  cv::Mat dst(bgr.rows, bgr.cols, CV_8UC3, out.bgr.data());
  bgr.copyTo(dst);
  return out;
}

MarkerDetector::MarkerDetector(DetectorConfig config) : config_(config) {
  if (config_.morph_px >= 2)
    kernel_ = cv::getStructuringElement(cv::MORPH_RECT, {config_.morph_px, config_.morph_px});
}

CameraView MarkerDetector::detect(const Image& image, const CameraModel* camera) {
  if (image.empty()) return {};
  return detect(as_mat(image), camera);
}

CameraView MarkerDetector::detect(const cv::Mat& bgr, const CameraModel* camera) {
  to_hsv(bgr);
  CameraView v;
  v.tip = find_in_hsv(config_.tip, camera);
  v.target = find_in_hsv(config_.target, camera);
  return v;
}

MarkerSighting MarkerDetector::find(const cv::Mat& bgr, const ColourRange& range,
                                    const CameraModel* camera) {
  to_hsv(bgr);
  return find_in_hsv(range, camera);
}

void MarkerDetector::to_hsv(const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::cvtColor(bgr, hsv_, cv::COLOR_BGR2HSV);  // 8-bit: H = deg / 2, S and V 0..255
}

MarkerSighting MarkerDetector::find_in_hsv(const ColourRange& r, const CameraModel* camera) {
  const double s0 = r.sat_min * 255, s1 = r.sat_max * 255;
  const double v0 = r.val_min * 255, v1 = r.val_max * 255;
  if (r.hue_tol_deg >= 180) {
    cv::inRange(hsv_, cv::Scalar(0, s0, v0), cv::Scalar(180, s1, v1), mask_);
  } else {
    const double lo = std::fmod(r.hue_deg - r.hue_tol_deg + 720.0, 360.0);
    const double hi = std::fmod(r.hue_deg + r.hue_tol_deg + 720.0, 360.0);
    if (lo <= hi) {
      cv::inRange(hsv_, cv::Scalar(lo / 2, s0, v0), cv::Scalar(hi / 2, s1, v1), mask_);
    } else {  // the band wraps past 0 deg (red)
      cv::inRange(hsv_, cv::Scalar(lo / 2, s0, v0), cv::Scalar(180, s1, v1), mask_);
      cv::inRange(hsv_, cv::Scalar(0, s0, v0), cv::Scalar(hi / 2, s1, v1), mask2_);
      cv::bitwise_or(mask_, mask2_, mask_);
    }
  }
  // clean up and find blobs only where the mask has pixels (with room for the morphology):
  // outside that box it is all zero, so the result is that of the whole image, for less
  MarkerSighting s;
  const cv::Rect any = cv::boundingRect(mask_);
  if (any.empty()) return s;
  const int margin = 2 * std::max(config_.morph_px, 1);
  const cv::Rect roi =
      cv::Rect(any.x - margin, any.y - margin, any.width + 2 * margin, any.height + 2 * margin) &
      cv::Rect(0, 0, mask_.cols, mask_.rows);
  cv::Mat work = mask_(roi);
  if (!kernel_.empty()) {
    cv::morphologyEx(work, work, cv::MORPH_OPEN, kernel_);
    cv::morphologyEx(work, work, cv::MORPH_CLOSE, kernel_);
  }

  // blobs by their outer contours (an order of magnitude cheaper than labelling every pixel);
  // contour area plus half the perimeter approximates the pixel count for ranking
  cv::findContours(work, contours_, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE, roi.tl());
  int best = -1;
  double best_size = 0;
  for (int i = 0; i < static_cast<int>(contours_.size()); ++i) {
    const double size = cv::contourArea(contours_[i]) + 0.5 * cv::arcLength(contours_[i], true);
    if (size > best_size) best_size = size, best = i;
  }
  if (best < 0) return s;
  const cv::Rect box = cv::boundingRect(contours_[best]);
  if (config_.reject_border &&
      (box.x == 0 || box.y == 0 || box.br().x == mask_.cols || box.br().y == mask_.rows))
    return s;

  // the blob's own pixels: its filled contour, minus its holes (AND with the mask)
  blob_.create(box.size(), CV_8U);
  blob_.setTo(0);
  cv::drawContours(blob_, contours_, best, 255, cv::FILLED, cv::LINE_8, cv::noArray(), 0,
                   -box.tl());
  cv::drawContours(blob_, contours_, best, 255, 1, cv::LINE_8, cv::noArray(), 0, -box.tl());
  cv::bitwise_and(blob_, mask_(box), blob_);
  const cv::Moments m = cv::moments(blob_, true);
  if (m.m00 < config_.min_area_px) return s;

  s.visible = true;
  s.area_px = m.m00;
  s.radius_px = std::sqrt(m.m00 / M_PI);
  // mean pixel index; pixel i's centre is at i + 0.5 (camera.hpp)
  s.px = Vec2(m.m10 / m.m00 + box.x + 0.5, m.m01 / m.m00 + box.y + 0.5);
  if (config_.centre == DetectorConfig::Centre::Sphere && camera) {
    Vec2 c;
    double radius = 0;
    // plausible: the visible part of a disc lies within one radius of its centre and spans
    // at least about one radius
    if (fit_sphere(contours_[best], mask_.size(), *camera, c, radius) &&
        (c - s.px).norm() <= radius && radius <= std::max(box.width, box.height) + 1.0) {
      s.px = c;
      s.radius_px = radius;
    }
  }
  return s;
}

bool MarkerDetector::fit_sphere(const std::vector<cv::Point>& contour, const cv::Size& image,
                                const CameraModel& camera, Vec2& centre, double& radius_px) {
  const int n = static_cast<int>(contour.size());
  if (n < 8) return false;
  // boundary points on the convex hull, except along long straight hull edges (cuts)
  cv::convexHull(contour, hull_, false, false);
  std::sort(hull_.begin(), hull_.end());  // contour order
  const int nh = static_cast<int>(hull_.size());
  if (nh < 3) return false;
  std::vector<cv::Point> hull_pts;
  for (int i : hull_) hull_pts.push_back(contour[i]);
  const double r_est = std::sqrt(std::max(1.0, cv::contourArea(hull_pts)) / M_PI);
  const double cut_len = std::max(4.0, 0.7 * r_est);
  auto on_border = [&](const cv::Point& p) {
    return p.x == 0 || p.y == 0 || p.x == image.width - 1 || p.y == image.height - 1;
  };
  boundary_.clear();
  for (int k = 0; k < nh; ++k) {
    const int a = hull_[k], b = hull_[(k + 1) % nh];
    const cv::Point2d pa = contour[a], pb = contour[b];
    const cv::Point2d e = pb - pa;
    const double len = std::hypot(e.x, e.y);
    if (!on_border(contour[a])) boundary_.emplace_back(pa.x + 0.5, pa.y + 0.5);
    if (len > cut_len || len < 1e-9) continue;
    for (int i = (a + 1) % n; i != b; i = (i + 1) % n) {
      const cv::Point2d p = contour[i];
      const double dist = std::abs(e.x * (p.y - pa.y) - e.y * (p.x - pa.x)) / len;
      if (dist <= 1.0 && !on_border(contour[i])) boundary_.emplace_back(p.x + 0.5, p.y + 0.5);
    }
  }

  // rays through the boundary points; a sphere's silhouette is the cone r . w = 1
  const double f = camera.focal_px(), cx = 0.5 * camera.width, cy = 0.5 * camera.height;
  const int m = static_cast<int>(boundary_.size());
  if (m < 6) return false;
  rays_.resize(m, 3);
  for (int i = 0; i < m; ++i)
    rays_.row(i) =
        Vec3((boundary_[i].x() - cx) / f, (boundary_[i].y() - cy) / f, 1).normalized().transpose();
  // distance of ray i from the cone w, in pixels (small-angle form of f (angle - alpha))
  auto residual = [&](const Vec3& w, int i) {
    const double wn = w.norm(), cos_a = 1.0 / wn, sin_a = std::sqrt(1.0 - cos_a * cos_a);
    return f * (cos_a - rays_.row(i).dot(w) / wn) / sin_a;
  };
  auto valid = [](const Vec3& w) { return w.allFinite() && w.norm() > 1.0; };
  constexpr double kInlierPx = 0.7;

  // RANSAC over deterministic, spread-out triples (i, i + m/3, i + 2m/3): something touching the
  // marker in the image (another red blob, a bright part of the tool) adds boundary points off
  // the marker's cone; the model most points agree with is the marker
  Vec3 best = Vec3::Zero();
  int best_count = 0;
  const int step = std::max(1, m / 3 / 24);
  for (int i = 0; i < m / 3; i += step) {
    Eigen::Matrix3d tri;
    tri << rays_.row(i), rays_.row(i + m / 3), rays_.row(i + 2 * m / 3);
    const Vec3 w = tri.partialPivLu().solve(Vec3::Ones());
    if (!valid(w)) continue;
    int count = 0;
    for (int k = 0; k < m; ++k) count += std::abs(residual(w, k)) < kInlierPx;
    if (count > best_count) best_count = count, best = w;
  }
  if (best_count < 6) return false;
  // least squares on the inliers, twice (the inlier set settles)
  for (int pass = 0; pass < 2; ++pass) {
    inliers_.clear();
    for (int k = 0; k < m; ++k)
      if (std::abs(residual(best, k)) < kInlierPx) inliers_.push_back(k);
    if (inliers_.size() < 6) break;
    Eigen::MatrixX3d a(inliers_.size(), 3);
    for (std::size_t k = 0; k < inliers_.size(); ++k) a.row(k) = rays_.row(inliers_[k]);
    const Vec3 w = a.colPivHouseholderQr().solve(Eigen::VectorXd::Ones(a.rows()));
    if (!valid(w)) break;
    best = w;
  }
  const Vec3 u = best.normalized();
  const double cos_a = 1.0 / best.norm(), sin_a = std::sqrt(1.0 - cos_a * cos_a);
  const double den = u.z() * u.z() - sin_a * sin_a;
  if (den <= 1e-9) return false;  // the silhouette is not an ellipse
  // centre of the silhouette ellipse (geometry.hpp: project_sphere with C = u, r = sin a)
  centre = Vec2(cx + f * u.x() * u.z() / den, cy + f * u.y() * u.z() / den);
  radius_px = f * sin_a / cos_a;
  return true;
}

}  // namespace calfree::vision
