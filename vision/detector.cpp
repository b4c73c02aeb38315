#include <calfree/vision/detector.hpp>
#include <calfree/vision/geometry.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>

namespace calfree::vision {

// detector.hpp: a colour table (colour_table() below)
struct ColourTable {
  std::vector<std::uint8_t> fine = std::vector<std::uint8_t>(std::size_t{1} << 24);
  std::vector<std::uint8_t> coarse = std::vector<std::uint8_t>(std::size_t{1} << 15);
};

namespace {

// why a marker is not found when no blob of its colour is there (MarkerSighting::why)
constexpr const char* kNoBlob = "not detected (no blob of its colour in the image)";

// mask = pixels of `hsv` (OpenCV's 8-bit HSV: H = deg / 2, S and V 0..255) within `r`
void threshold(const cv::Mat& hsv, const ColourRange& r, cv::Mat& mask, cv::Mat& scratch) {
  const double s0 = r.sat_min * 255, s1 = r.sat_max * 255;
  const double v0 = r.val_min * 255, v1 = r.val_max * 255;
  if (r.hue_tol_deg >= 180) {
    cv::inRange(hsv, cv::Scalar(0, s0, v0), cv::Scalar(180, s1, v1), mask);
    return;
  }
  const double lo = std::fmod(r.hue_deg - r.hue_tol_deg + 720.0, 360.0);
  const double hi = std::fmod(r.hue_deg + r.hue_tol_deg + 720.0, 360.0);
  if (lo <= hi) {
    cv::inRange(hsv, cv::Scalar(lo / 2, s0, v0), cv::Scalar(hi / 2, s1, v1), mask);
  } else {  // the band wraps past 0 deg (red)
    cv::inRange(hsv, cv::Scalar(lo / 2, s0, v0), cv::Scalar(180, s1, v1), mask);
    cv::inRange(hsv, cv::Scalar(0, s0, v0), cv::Scalar(hi / 2, s1, v1), scratch);
    cv::bitwise_or(mask, scratch, mask);
  }
}

// The colour table of two ranges: for every BGR colour (index b << 16 | g << 8 | r), bit 0 set
// when OpenCV's HSV of it lies in `a`, bit 1 when in `b`. Built from cvtColor and inRange
// themselves, so a lookup gives exactly their mask. 16 MiB, built once per pair of ranges in
// a process (about 0.2 s) and shared by every detector that uses them. Most pixels of an image
// are far from both ranges, so a coarse table of 8 x 8 x 8 colour blocks (32 KiB, in the
// first-level cache) answers for them, and only blocks that straddle a range's edge
// (kMixed) look in the fine table.
constexpr std::uint8_t kMixed = 0x80;

std::shared_ptr<const ColourTable> colour_table(const ColourRange& a, const ColourRange& b) {
  using Key = std::array<double, 12>;
  const Key key{a.hue_deg, a.hue_tol_deg, a.sat_min, a.sat_max, a.val_min, a.val_max,
                b.hue_deg, b.hue_tol_deg, b.sat_min, b.sat_max, b.val_min, b.val_max};
  static std::mutex mutex;
  static std::map<Key, std::weak_ptr<const ColourTable>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  if (auto t = cache[key].lock()) return t;
  auto table = std::make_shared<ColourTable>();
  cv::Mat bgr(256, 256, CV_8UC3), hsv, ma, mb, scratch;
  for (int r = 0; r < 256; ++r)
    for (int c = 0; c < 256; ++c) bgr.at<cv::Vec3b>(r, c) = {0, std::uint8_t(r), std::uint8_t(c)};
  for (int blue = 0; blue < 256; ++blue) {
    // this plane: every (g, r) = (row, column) with this blue
    for (int r = 0; r < 256; ++r) {
      cv::Vec3b* row = bgr.ptr<cv::Vec3b>(r);
      for (int c = 0; c < 256; ++c) row[c][0] = std::uint8_t(blue);
    }
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    threshold(hsv, a, ma, scratch);
    threshold(hsv, b, mb, scratch);
    std::uint8_t* out = table->fine.data() + (std::size_t(blue) << 16);
    for (int r = 0; r < 256; ++r) {
      const std::uint8_t* pa = ma.ptr<std::uint8_t>(r);
      const std::uint8_t* pb = mb.ptr<std::uint8_t>(r);
      for (int c = 0; c < 256; ++c) out[r * 256 + c] = (pa[c] ? 1 : 0) | (pb[c] ? 2 : 0);
    }
  }
  // the coarse blocks: their common bits, or kMixed
  std::vector<int> first(table->coarse.size(), -1);
  for (std::size_t i = 0; i < table->fine.size(); ++i) {
    const std::size_t block = ((i >> 19) << 10) | (((i >> 11) & 31) << 5) | ((i >> 3) & 31);
    const std::uint8_t v = table->fine[i];
    if (first[block] < 0)
      first[block] = v, table->coarse[block] = v;
    else if (first[block] != v)
      table->coarse[block] = kMixed;
  }
  cache[key] = table;
  return table;
}

// The entry of BGR pixel `p` (3 bytes): the coarse block's, or the fine one where the block is
// mixed.
inline std::uint8_t lookup(const ColourTable& table, const std::uint8_t* p) {
  const std::uint8_t c = table.coarse[((p[0] >> 3) << 10) | ((p[1] >> 3) << 5) | (p[2] >> 3)];
  return c != kMixed ? c : table.fine[(std::size_t{p[0]} << 16) | (std::size_t{p[1]} << 8) | p[2]];
}

// mask(s) of a BGR or BGRA image (CN bytes a pixel) through a colour table: `first` gets bit
// `bit` of each entry, and `second` (if given) bit 1, in the same pass
template <int CN>
void classify(const ColourTable& table, const cv::Mat& bgr, int bit, cv::Mat& first,
              cv::Mat* second) {
  const std::uint8_t want = std::uint8_t(1u << bit);
  first.create(bgr.size(), CV_8U);
  if (second) second->create(bgr.size(), CV_8U);
  for (int y = 0; y < bgr.rows; ++y) {
    const std::uint8_t* p = bgr.ptr<std::uint8_t>(y);
    std::uint8_t* a = first.ptr<std::uint8_t>(y);
    std::uint8_t* b = second ? second->ptr<std::uint8_t>(y) : nullptr;
    for (int x = 0; x < bgr.cols; ++x, p += CN) {
      const std::uint8_t c = lookup(table, p);
      a[x] = c & want ? 255 : 0;
      if (b) b[x] = c & 2 ? 255 : 0;
    }
  }
}

void classify(const ColourTable& table, const cv::Mat& bgr, int bit, cv::Mat& first,
              cv::Mat* second) {
  if (bgr.channels() == 4) return classify<4>(table, bgr, bit, first, second);
  classify<3>(table, bgr, bit, first, second);
}

// The bounding boxes of the grid points (pitch k) whose colour is in range, for bit 0 and 1.
template <int CN>
void sparse_hits(const ColourTable& table, const cv::Mat& bgr, int k, cv::Rect hits[2]) {
  int x0[2] = {bgr.cols, bgr.cols}, y0[2] = {bgr.rows, bgr.rows};
  int x1[2] = {-1, -1}, y1[2] = {-1, -1};
  const int step = CN * k;
  for (int y = 0; y < bgr.rows; y += k) {
    const std::uint8_t* row = bgr.ptr<std::uint8_t>(y);
    const std::uint8_t* end = row + CN * bgr.cols;
    for (const std::uint8_t* p = row; p < end; p += step) {
      const std::uint8_t c = lookup(table, p);
      if (!c) continue;
      const int x = static_cast<int>(p - row) / CN;
      for (int m = 0; m < 2; ++m)
        if (c & (1u << m)) {
          x0[m] = std::min(x0[m], x), x1[m] = std::max(x1[m], x);
          y0[m] = std::min(y0[m], y), y1[m] = std::max(y1[m], y);
        }
    }
  }
  for (int m = 0; m < 2; ++m)
    hits[m] = x1[m] < 0 ? cv::Rect() : cv::Rect(x0[m], y0[m], x1[m] - x0[m] + 1, y1[m] - y0[m] + 1);
}

void sparse_hits(const ColourTable& table, const cv::Mat& bgr, int k, cv::Rect hits[2]) {
  if (bgr.channels() == 4) return sparse_hits<4>(table, bgr, k, hits);
  sparse_hits<3>(table, bgr, k, hits);
}

}  // namespace

Fields<ColourRange> ColourRange::fields(const std::string& what) {
  using R = ColourRange;
  using namespace param;
  const std::string m = what + " marker: ";
  return {
      field("hue_deg", &R::hue_deg, "deg", m + "centre of the hue band", 0, 360),
      field("hue_tol_deg", &R::hue_tol_deg, "deg", m + "half width of the hue band (180: any hue)",
            0, 180),
      field("sat_min", &R::sat_min, "", m + "lowest saturation, 0..1", 0, 1),
      field("sat_max", &R::sat_max, "", m + "highest saturation, 0..1", 0, 1),
      field("val_min", &R::val_min, "", m + "lowest value (brightness), 0..1", 0, 1),
      field("val_max", &R::val_max, "", m + "highest value (brightness), 0..1", 0, 1),
  };
}

void ColourRange::check(const Params& p, const std::string& prefix) const {
  if (sat_min > sat_max) p.fail(prefix + "sat_min", "is above " + prefix + "sat_max");
  if (val_min > val_max) p.fail(prefix + "val_min", "is above " + prefix + "val_max");
}

Fields<DetectorConfig> DetectorConfig::fields() {
  using D = DetectorConfig;
  using namespace param;
  return list<D>(
      group("tip.", &D::tip, ColourRange::fields("white tip")),
      group("target.", &D::target, ColourRange::fields("red target")),
      field("morph_px", &D::morph_px, "px",
            "side of the opening/closing kernel that cleans noise (0 or 1: off)", 0, 31),
      field("min_area_px", &D::min_area_px, "px",
            "smallest blob taken for a marker; smaller means not visible", 1),
      field("reject_border", &D::reject_border, "",
            "a blob touching the image border is cut off: not visible, unless centre: sphere "
            "finds its centre, inside the image, from the rest of its outline"),
      one_of("centre", &D::centre, {{"sphere", Centre::Sphere}, {"centroid", Centre::Centroid}},
             "marker position: sphere (silhouette fit, robust to partial occlusion) or centroid "
             "(mean of the blob's pixels)"));
}

void DetectorConfig::check(const Params& p, const std::string& prefix) const {
  tip.check(p, prefix + "tip.");
  target.check(p, prefix + "target.");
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

MarkerDetector::MarkerDetector(DetectorConfig config)
    : config_(config), table_(colour_table(config_.tip, config_.target)) {
  if (config_.morph_px >= 2)
    kernel_ = cv::getStructuringElement(cv::MORPH_RECT, {config_.morph_px, config_.morph_px});
}

bool MarkerDetector::matches(const std::array<std::uint8_t, 3>& bgr) const {
  return lookup(*table_, bgr.data()) != 0;
}

CameraView MarkerDetector::detect(const Image& image, const CameraModel* camera) {
  if (image.empty()) return {};
  return detect(as_mat(image), camera);
}

CameraView MarkerDetector::detect(const cv::Mat& bgr, const CameraModel* camera) {
  CV_Assert(bgr.type() == CV_8UC3 || bgr.type() == CV_8UC4);
  CameraView v;
  MarkerSighting* out[2] = {&v.tip, &v.target};
  const int k = std::max(1, config_.morph_px);
  if (k == 1) {  // no opening: every pixel may be a marker's, so the whole image, both masks
    classify(*table_, bgr, 0, masks_[0], &masks_[1]);
    for (int m = 0; m < 2; ++m) *out[m] = *find_in(masks_[m], {0, 0}, bgr.size(), camera, false);
    return v;
  }
  // The opening keeps only pixels of k x k squares wholly inside the mask, and a grid of pitch
  // k meets every such square: the grid's hits bound every blob that survives, exactly. So the
  // colours are looked up on the grid (1 / k^2 of the pixels), and in full only in a box
  // around each marker's hits, wide enough for the squares and the closing.
  cv::Rect hits[2];
  sparse_hits(*table_, bgr, k, hits);
  const int grow = 4 * k;
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  for (int m = 0; m < 2; ++m) {
    if (hits[m].empty()) {  // no blob survives the opening: not visible
      out[m]->why = kNoBlob;
      continue;
    }
    const cv::Rect w = cv::Rect(hits[m].x - grow, hits[m].y - grow, hits[m].width + 2 * grow,
                                hits[m].height + 2 * grow) &
                       image;
    classify(*table_, bgr(w), m, masks_[m], nullptr);
    if (auto s = find_in(masks_[m], w.tl(), bgr.size(), camera, w != image)) {
      *out[m] = *s;
      continue;
    }
    // (not expected: the box is wide enough by construction) the whole image decides
    classify(*table_, bgr, m, masks_[m], nullptr);
    *out[m] = *find_in(masks_[m], {0, 0}, bgr.size(), camera, false);
  }
  return v;
}

MarkerSighting MarkerDetector::find(const cv::Mat& bgr, const ColourRange& range,
                                    const CameraModel* camera) {
  CV_Assert(bgr.type() == CV_8UC3);
  const auto table = colour_table(range, range);
  classify(*table, bgr, 0, masks_[0], nullptr);
  return *find_in(masks_[0], {0, 0}, bgr.size(), camera, false);
}

std::optional<MarkerSighting> MarkerDetector::find_in(cv::Mat& mask, const cv::Point& offset,
                                                      const cv::Size& image,
                                                      const CameraModel* camera, bool window) {
  // clean up and find blobs only where the mask has pixels (with room for the morphology):
  // outside that box it is all zero, so the result is that of the whole mask, for less
  MarkerSighting s;
  const cv::Rect any = cv::boundingRect(mask);
  if (any.empty()) {
    s.why = kNoBlob;
    return s;
  }
  const int margin = 2 * std::max(config_.morph_px, 1);
  const cv::Rect roi =
      cv::Rect(any.x - margin, any.y - margin, any.width + 2 * margin, any.height + 2 * margin) &
      cv::Rect(0, 0, mask.cols, mask.rows);
  cv::Mat work = mask(roi);
  if (!kernel_.empty()) {
    cv::morphologyEx(work, work, cv::MORPH_OPEN, kernel_);
    cv::morphologyEx(work, work, cv::MORPH_CLOSE, kernel_);
  }

  // blobs by their outer contours (an order of magnitude cheaper than labelling every pixel);
  // contour area plus half the perimeter approximates the pixel count for ranking. Contours
  // come in image coordinates.
  cv::findContours(work, contours_, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE, roi.tl() + offset);
  int best = -1;
  double best_size = 0;
  for (int i = 0; i < static_cast<int>(contours_.size()); ++i) {
    const double size = cv::contourArea(contours_[i]) + 0.5 * cv::arcLength(contours_[i], true);
    if (size > best_size) best_size = size, best = i;
  }
  if (best < 0) {
    s.why = kNoBlob;
    return s;
  }
  const cv::Rect box = cv::boundingRect(contours_[best]);
  if (window) {
    // a blob reaching the window's edge (where that is not the image's) may go on beyond it:
    // only the whole image tells its true extent
    const cv::Rect w(offset, mask.size());
    if ((box.x <= w.x && w.x > 0) || (box.y <= w.y && w.y > 0) ||
        (box.br().x >= w.br().x && w.br().x < image.width) ||
        (box.br().y >= w.br().y && w.br().y < image.height))
      return std::nullopt;
  }
  // a blob touching the border is cut off: its centroid is not the marker's. The sphere fit
  // finds the centre from the rest of the outline (it leaves border points out), so with it a
  // cut blob stays visible if its centre is in the image; without the fit it is not visible
  const bool cut =
      box.x == 0 || box.y == 0 || box.br().x == image.width || box.br().y == image.height;
  const bool sphere = config_.centre == DetectorConfig::Centre::Sphere && camera;
  auto cut_why = [&] {
    return std::string("cut off by the image border (its blob touches the ") +
           (box.x == 0                  ? "left"
            : box.br().x == image.width ? "right"
            : box.y == 0                ? "top"
                                        : "bottom") +
           " edge)";
  };
  if (config_.reject_border && cut && !sphere) {
    s.why = cut_why();
    return s;
  }

  // the blob's own pixels: its filled contour, minus its holes (AND with the mask); with no
  // other blob, the mask in its box is just that
  cv::Mat own = mask(box - offset);
  if (contours_.size() > 1) {
    blob_.create(box.size(), CV_8U);
    blob_.setTo(0);
    cv::drawContours(blob_, contours_, best, 255, cv::FILLED, cv::LINE_8, cv::noArray(), 0,
                     -box.tl());
    cv::drawContours(blob_, contours_, best, 255, 1, cv::LINE_8, cv::noArray(), 0, -box.tl());
    cv::bitwise_and(blob_, own, blob_);
    own = blob_;
  }
  const cv::Moments m = cv::moments(own, true);
  if (m.m00 < config_.min_area_px) {
    char text[96];
    std::snprintf(text, sizeof text, "too small (a blob of %.0f px, min_area_px %.0f)", m.m00,
                  config_.min_area_px);
    s.why = text;
    return s;
  }

  s.visible = true;
  s.area_px = m.m00;
  s.radius_px = std::sqrt(m.m00 / M_PI);
  // mean pixel index; pixel i's centre is at i + 0.5 (camera.hpp)
  s.px = Vec2(m.m10 / m.m00 + box.x + 0.5, m.m01 / m.m00 + box.y + 0.5);
  if (sphere) {
    Vec2 c;
    double radius = 0;
    // plausible: the visible part of a disc lies within one radius of its centre and spans
    // at least about one radius
    const bool fitted = fit_sphere(contours_[best], image, *camera, c, radius) &&
                        (c - s.px).norm() <= radius &&
                        radius <= std::max(box.width, box.height) + 1.0;
    if (fitted && camera->in_image(c, 0.0)) {
      s.px = c;
      s.radius_px = radius;
    } else if (fitted && !cut) {
      // the ball's centre is past the edge though its visible part is not at the border (the
      // part near the border is hidden, e.g. behind the tip marker): the ball is out of the
      // image, as the projected cameras say of it; a sighting's pixel lies in its image
      MarkerSighting none;
      none.why = out_of_image_why(*camera, c, c, c, "its sphere fit's centre at");
      return none;
    } else if (config_.reject_border && cut) {
      MarkerSighting none;
      none.why = cut_why() + " and its centre is not in the image";
      return none;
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
  // distance of ray i from the cone w, in pixels (small-angle form of f (angle - alpha)): for
  // a cone, |f (cos a - r_i . w / |w|) / sin a| = |r_i . w - 1| * scale(w)
  auto scale = [&](const Vec3& w) {
    const double wn = w.norm(), cos_a = 1.0 / wn;
    return f / (wn * std::sqrt(1.0 - cos_a * cos_a));
  };
  auto valid = [](const Vec3& w) { return w.allFinite() && w.norm() > 1.0; };
  constexpr double kInlierPx = 0.7;
  constexpr double kAcceptShare = 0.9;

  // RANSAC over deterministic, spread-out triples (i, i + m/3, i + 2m/3): something touching the
  // marker in the image (another red blob, a bright part of the tool) adds boundary points off
  // the marker's cone; the model most points agree with is the marker
  Vec3 best = Vec3::Zero();
  int best_count = 0;
  const int step = std::max(1, m / 3 / 24);
  auto residuals = [&](const Vec3& w) -> Eigen::VectorXd {
    return ((rays_ * w).array() - 1.0).abs() * scale(w);
  };
  for (int i = 0; i < m / 3; i += step) {
    Eigen::Matrix3d tri;
    tri << rays_.row(i), rays_.row(i + m / 3), rays_.row(i + 2 * m / 3);
    const Vec3 w = tri.partialPivLu().solve(Vec3::Ones());
    if (!valid(w)) continue;
    const int count = static_cast<int>((residuals(w).array() < kInlierPx).count());
    if (count > best_count) best_count = count, best = w;
    // nearly every point on one cone: no other triple can do much better (the refinement
    // below takes all inliers anyway)
    if (best_count >= kAcceptShare * m) break;
  }
  if (best_count < 6) return false;
  // least squares on the inliers, twice (the inlier set settles)
  for (int pass = 0; pass < 2; ++pass) {
    inliers_.clear();
    const Eigen::VectorXd r = residuals(best);
    for (int k = 0; k < m; ++k)
      if (r[k] < kInlierPx) inliers_.push_back(k);
    if (inliers_.size() < 6) break;
    Eigen::MatrixX3d a(inliers_.size(), 3);
    for (std::size_t k = 0; k < inliers_.size(); ++k) a.row(k) = rays_.row(inliers_[k]);
    const Vec3 w = a.colPivHouseholderQr().solve(Eigen::VectorXd::Ones(a.rows()));
    if (!valid(w)) break;
    best = w;
  }
  // the cone as a sphere at distance 1: centre u, radius sin a
  const Vec3 u = best.normalized();
  const double sin_a = std::sqrt(1.0 - 1.0 / best.squaredNorm());
  if (u.z() * u.z() - sin_a * sin_a <= 1e-9) return false;  // the silhouette is not an ellipse
  const SphereImage img = sphere_image(camera, u, sin_a);
  centre = img.centre;
  // the silhouette's equivalent radius, as project_sphere's area gives it (off the optical axis
  // the ellipse is larger than the on-axis f tan a); the boundary pixels' centres lie about half
  // a pixel inside the silhouette's edge
  radius_px = std::sqrt(img.area_px / M_PI) + 0.5;
  return true;
}

}  // namespace calfree::vision
