// The figure module: PNGs written with PLplot, read back with OpenCV.
#include <calfree/engine/plot.hpp>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using calfree::plot::Heatmap;
using calfree::plot::kPalette;
using calfree::plot::Panel;
using calfree::plot::Rgb;
using calfree::plot::Series;

namespace {

std::string tmp(const std::string& name) {
  fs::create_directories(TEST_TMP);
  const std::string p = std::string(TEST_TMP) + "/" + name;
  fs::remove(p);
  return p;
}

cv::Mat read(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  EXPECT_FALSE(img.empty()) << path;
  return img;
}

// Pixels within `tol` of `c` on every channel, and their bounding box.
struct Hits {
  int count = 0;
  cv::Rect box;
};
Hits find(const cv::Mat& bgr, Rgb c, int tol = 12) {
  Hits h;
  int x0 = bgr.cols, y0 = bgr.rows, x1 = -1, y1 = -1;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const auto& p = bgr.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - c.r) <= tol && std::abs(p[1] - c.g) <= tol &&
          std::abs(p[0] - c.b) <= tol) {
        ++h.count;
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
      }
    }
  if (h.count > 0) h.box = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  return h;
}

int dark_pixels(const cv::Mat& bgr) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return cv::countNonZero(grey < 100);
}

Series sine(const std::string& label, double phase, Series::Style style, int n = 60) {
  Series s;
  s.label = label;
  s.style = style;
  for (int i = 0; i < n; ++i) {
    s.x.push_back(i * 0.1);
    s.y.push_back(std::sin(i * 0.1 + phase) * 40);
  }
  return s;
}

Panel two_series() {
  Panel p;
  p.title = "Tracking error";
  p.xlabel = "time [s]";
  p.ylabel = "distance [mm]";
  p.series = {sine("d1 (camera 1)", 0, Series::Style::Line),
              sine("d2 (camera 2)", 1.5, Series::Style::LinePoints, 25)};
  return p;
}

}  // namespace

TEST(Plot, WritesPngOfRequestedSizeWithSeriesColours) {
  const auto path = tmp("two_panels.png");
  Panel b;
  b.title = "Scatter";
  b.xlabel = "x";
  b.ylabel = "y";
  b.series = {sine("samples", 0.3, Series::Style::Points, 40)};
  b.series[0].color = 3;
  calfree::plot::write_png(path, {two_series(), b}, 900, 420);
  const cv::Mat img = read(path);
  ASSERT_EQ(img.cols, 900);
  ASSERT_EQ(img.rows, 420);
  // background white
  EXPECT_EQ(img.at<cv::Vec3b>(2, 2), cv::Vec3b(255, 255, 255));
  // auto colours 0 and 1 in the left panel, the explicit colour 3 in the right one
  const Hits c0 = find(img, kPalette[0]), c1 = find(img, kPalette[1]), c3 = find(img, kPalette[3]);
  EXPECT_GT(c0.count, 200);
  EXPECT_GT(c1.count, 200);
  EXPECT_GT(c3.count, 200);
  EXPECT_LT(c0.box.x + c0.box.width, 460);
  EXPECT_GT(c3.box.x, 450);
  EXPECT_EQ(find(img, kPalette[2], 6).count, 0);  // never handed out
  EXPECT_GT(dark_pixels(img), 500);               // text and axes
}

TEST(Plot, RowsLayoutAndEmptySeriesSkipped) {
  const auto path = tmp("grid.png");
  std::vector<Panel> panels(4, two_series());
  panels[1].series.insert(panels[1].series.begin(), Series{"empty", {}, {}});
  panels[3].log_y = true;
  for (auto& s : panels[3].series)
    for (auto& y : s.y) y = std::exp(y / 10);
  calfree::plot::write_png(path, panels, 800, 700, 2);
  const cv::Mat img = read(path);
  ASSERT_EQ(img.cols, 800);
  ASSERT_EQ(img.rows, 700);
  // every quadrant holds the first two colours; the empty series took no colour
  for (int q = 0; q < 4; ++q) {
    const cv::Mat quad = img(cv::Rect((q % 2) * 400, (q / 2) * 350, 400, 350));
    EXPECT_GT(find(quad, kPalette[0]).count, 100) << q;
    EXPECT_GT(find(quad, kPalette[1]).count, 50) << q;
    EXPECT_EQ(find(quad, kPalette[2], 6).count, 0) << q;
  }
}

TEST(Plot, EqualAxesKeepCirclesRound) {
  const auto path = tmp("equal.png");
  Panel p;
  p.title = "Tip locus";
  p.xlabel = "x [mm]";
  p.ylabel = "y [mm]";
  p.equal_axes = true;
  Series s{"circle r = 5 mm", {}, {}};
  for (int i = 0; i <= 200; ++i) {
    s.x.push_back(100 + 5 * std::cos(i * 2 * std::numbers::pi / 200));
    s.y.push_back(-20 + 5 * std::sin(i * 2 * std::numbers::pi / 200));
  }
  p.series = {s};
  calfree::plot::write_png(path, {p}, 900, 450);
  const cv::Mat img = read(path);
  // the legend sample line is colour 0 too: measure the circle only, the biggest blob
  cv::Mat mask(img.rows, img.cols, CV_8U, cv::Scalar(0));
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto& px = img.at<cv::Vec3b>(y, x);
      const Rgb c = kPalette[0];
      mask.at<uchar>(y, x) =
          std::abs(px[2] - c.r) < 40 && std::abs(px[1] - c.g) < 40 && std::abs(px[0] - c.b) < 40
              ? 255
              : 0;
    }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids);
  int best = 1;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  ASSERT_GT(n, 1);
  const int w = stats.at<int>(best, cv::CC_STAT_WIDTH), h = stats.at<int>(best, cv::CC_STAT_HEIGHT);
  EXPECT_GT(h, 200);
  EXPECT_NEAR(static_cast<double>(w) / h, 1.0, 0.04) << w << " x " << h;
}

TEST(Plot, PanelWithoutDataStillRenders) {
  const auto path = tmp("no_data.png");
  Panel p;
  p.title = "Nothing yet";
  p.xlabel = "episode";
  p.ylabel = "J [px]";
  p.series = {Series{"empty", {}, {}}, Series{"all NaN", {1, 2}, {std::nan(""), std::nan("")}}};
  calfree::plot::write_png(path, {p}, 500, 400);
  const cv::Mat img = read(path);
  ASSERT_EQ(img.cols, 500);
  ASSERT_EQ(img.rows, 400);
  // "no data" in grey near the middle
  const cv::Mat middle = img(cv::Rect(150, 150, 200, 100));
  EXPECT_GT(find(middle, {120, 120, 120}, 30).count, 50);
  for (const Rgb& c : kPalette) EXPECT_LT(find(img, c, 6).count, 5);

  // no panels at all: one empty panel
  const auto none = tmp("no_panels.png");
  calfree::plot::write_png(none, {}, 300, 200);
  EXPECT_EQ(read(none).cols, 300);
}

TEST(Plot, UnwritablePathThrowsNamingIt) {
  const std::string bad = std::string(TEST_TMP) + "/no/such/folder/fig.png";
  try {
    calfree::plot::write_png(bad, {two_series()});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  Heatmap m;
  EXPECT_THROW(calfree::plot::write_heatmap_png(bad, m), std::runtime_error);
  EXPECT_FALSE(fs::exists(bad));
  // the module still works afterwards
  const auto ok = tmp("after_error.png");
  calfree::plot::write_png(ok, {two_series()}, 400, 300);
  EXPECT_EQ(read(ok).rows, 300);
}

TEST(Plot, BadArgumentsAreRejected) {
  const auto path = tmp("bad.png");
  Panel p;
  p.series = {Series{"a", {1, 2, 3}, {1, 2}}};
  EXPECT_THROW(calfree::plot::write_png(path, {p}), std::invalid_argument);
  EXPECT_THROW(calfree::plot::write_png(path, {two_series()}, 0, 100), std::invalid_argument);
  EXPECT_THROW(calfree::plot::write_png(path, {two_series()}, 100, 100, 0), std::invalid_argument);
  Panel r = two_series();
  r.xrange = std::pair{2.0, 2.0};
  EXPECT_THROW(calfree::plot::write_png(path, {r}), std::invalid_argument);
  r.xrange.reset();
  r.log_y = true;
  r.yrange = std::pair{0.0, 10.0};
  EXPECT_THROW(calfree::plot::write_png(path, {r}), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path));  // rejected before anything was written
  Heatmap m;
  m.cols = 2, m.rows = 2;
  m.values = {1, 2, 3};
  EXPECT_THROW(calfree::plot::write_heatmap_png(path, m), std::invalid_argument);
}

// Explicit ranges set the axes and clip what lies outside: with x in [0, 2] and y in [0, 50], a
// line at y = 10 over x in [-5, 10] spans the plot box's width, a line at x = 1 over y in
// [-100, 100] its height, so the first sits 1/5 of the box up and the second in its middle; a
// line at y = 100 is not drawn at all (it is, with the ranges taken from the data). The series
// have no labels, so no legend: every pixel of a colour is its line's.
TEST(Plot, ExplicitRangesClipTheData) {
  auto line = [](double x0, double y0, double x1, double y1, int color) {
    Series s;
    s.color = color;
    for (int i = 0; i <= 100; ++i) {
      s.x.push_back(x0 + (x1 - x0) * i / 100.0);
      s.y.push_back(y0 + (y1 - y0) * i / 100.0);
    }
    return s;
  };
  Panel p;
  p.series = {line(-5, 10, 10, 10, 0), line(1, -100, 1, 100, 1), line(-5, 100, 10, 100, 3)};
  p.xrange = std::pair{0.0, 2.0};
  p.yrange = std::pair{0.0, 50.0};
  const auto path = tmp("ranges.png");
  calfree::plot::write_png(path, {p}, 600, 400);
  const cv::Mat img = read(path);
  const cv::Rect across = find(img, kPalette[0], 40).box, up = find(img, kPalette[1], 40).box;
  ASSERT_GT(across.width, 300) << "the y = 10 line is missing or short";
  ASSERT_GT(up.height, 200) << "the x = 1 line is missing or short";
  // the box: the clipped lines' extents
  const double left = across.x, right = across.x + across.width - 1;
  const double top = up.y, bottom = up.y + up.height - 1;
  EXPECT_NEAR(up.x + (up.width - 1) / 2.0, (left + right) / 2, 3) << "x = 1 is not mid-box";
  EXPECT_NEAR(across.y + (across.height - 1) / 2.0, bottom - (bottom - top) / 5, 3)
      << "y = 10 is not 1/5 up the box";
  EXPECT_EQ(find(img, kPalette[3], 30).count, 0) << "the y = 100 line was drawn";

  // the same panel with the ranges from the data: the y = 100 line is there, the box is wider
  p.xrange.reset();
  p.yrange.reset();
  const auto free_path = tmp("ranges_free.png");
  calfree::plot::write_png(free_path, {p}, 600, 400);
  const cv::Mat free_img = read(free_path);
  EXPECT_GT(find(free_img, kPalette[3], 40).box.width, 300);
  EXPECT_LT(find(free_img, kPalette[1], 40).box.width, 10);
  EXPECT_GT(std::abs(find(free_img, kPalette[1], 40).box.x - up.x), 20)
      << "x = 1 stays where the range [0, 2] put it";
}

TEST(Heatmap, CellsInViridisEmptyCellsWhite) {
  const auto path = tmp("heatmap.png");
  Heatmap m;
  m.title = "Database fill";
  m.xlabel = "u cell";
  m.ylabel = "v cell";
  m.colorbar_label = "entries";
  m.cols = 13, m.rows = 20;
  for (int j = 0; j < m.rows; ++j)
    for (int i = 0; i < m.cols; ++i)
      m.values.push_back((i + j) % 7 == 0 ? std::nan("") : static_cast<double>(i * j));
  calfree::plot::write_heatmap_png(path, m, 700, 600);
  const cv::Mat img = read(path);
  ASSERT_EQ(img.cols, 700);
  ASSERT_EQ(img.rows, 600);
  EXPECT_GT(find(img, {68, 1, 84}, 8).count, 300);     // the low end (a row and column of 0)
  EXPECT_GT(find(img, {253, 231, 37}, 8).count, 300);  // the high end
  // cell (0, 0) is NaN: white. It is the bottom-left cell; sample inside it.
  const Hits low = find(img, {68, 1, 84}, 8);
  const int cx = low.box.x + 10, cy = low.box.y + low.box.height - 6;
  EXPECT_EQ(img.at<cv::Vec3b>(cy, cx), cv::Vec3b(255, 255, 255)) << cx << "," << cy;
}

TEST(Heatmap, AllEmptyMapStillRenders) {
  const auto path = tmp("heatmap_empty.png");
  Heatmap m;
  m.title = "Empty";
  m.cols = 3, m.rows = 2;
  m.values.assign(6, std::nan(""));
  calfree::plot::write_heatmap_png(path, m, 400, 300);
  const cv::Mat img = read(path);
  EXPECT_EQ(img.cols, 400);
  EXPECT_GT(find(img, {120, 120, 120}, 30).count, 30);  // "no data"
  EXPECT_EQ(find(img, {68, 1, 84}, 8).count, 0);        // and no colour bar
  Heatmap none;
  const auto path0 = tmp("heatmap_none.png");
  calfree::plot::write_heatmap_png(path0, none, 300, 300);
  EXPECT_EQ(read(path0).rows, 300);
}

TEST(Plot, TwoThreadsDrawAtOnce) {
  const auto a = tmp("thread_a.png"), b = tmp("thread_b.png");
  std::exception_ptr ea, eb;
  std::thread ta([&] {
    try {
      for (int i = 0; i < 3; ++i) calfree::plot::write_png(a, {two_series(), two_series()});
    } catch (...) {
      ea = std::current_exception();
    }
  });
  std::thread tb([&] {
    try {
      Heatmap m;
      m.cols = 13, m.rows = 20;
      for (int k = 0; k < 260; ++k) m.values.push_back(k);
      for (int i = 0; i < 3; ++i) calfree::plot::write_heatmap_png(b, m);
    } catch (...) {
      eb = std::current_exception();
    }
  });
  ta.join();
  tb.join();
  EXPECT_FALSE(ea);
  EXPECT_FALSE(eb);
  EXPECT_EQ(read(a).cols, 1000);
  EXPECT_EQ(read(b).cols, 700);
}

TEST(Plot, PrintsNothing) {
  const auto path = tmp("quiet.png");
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  Panel empty;
  calfree::plot::write_png(path, {two_series(), empty});
  Heatmap m;
  m.cols = 2, m.rows = 1;
  m.values = {1, std::nan("")};
  calfree::plot::write_heatmap_png(path, m);
  EXPECT_THROW(calfree::plot::write_png("/proc/no/fig.png", {two_series()}), std::runtime_error);
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}
