// PLplot draws into a memory buffer (the Cairo "memcairo" device, the same renderer as
// "pngcairo") and OpenCV encodes the PNG: PLplot's own file output calls exit() when a file
// cannot be opened and drops write errors, and here both become exceptions.
#include <calfree/engine/plot.hpp>

#include <plplot/plstream.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>

namespace calfree::plot {
namespace {

// PLplot keeps its streams, fonts and drivers in globals.
std::mutex& plplot_mutex() {
  static std::mutex m;
  return m;
}

// The C++ binding ends the whole library (plend: drivers unloaded, fonts freed) when its last
// stream goes, and the next figure would load the Cairo driver and the fonts again. One idle
// stream lives as long as the process instead: never destroyed on purpose, and held here so
// leak checkers see it.
[[gnu::used]] plstream* g_keeper = nullptr;

// Called under the mutex before each figure.
void prepare_plplot() {
  static bool has_device = false;
  if (!has_device) {
    // without its device plinit would ask on stdin for another one
    const char* menus[512];
    const char* names[512];
    const char** menus_p = menus;
    const char** names_p = names;
    int n = 512;
    plgDevs(&menus_p, &names_p, &n);
    for (int i = 0; i < n; ++i) has_device = has_device || std::strcmp(names[i], "memcairo") == 0;
    if (!has_device)
      throw std::runtime_error(
          "PLplot has no \"memcairo\" device (Debian package plplot-driver-cairo)");
  }
  if (g_keeper == nullptr) g_keeper = new plstream();
}

// cmap0 slots (slot 0, kWhite, is never named; clang warns about an unused constant)
[[maybe_unused]] constexpr PLINT kWhite = 0, kInk = 1, kGrid = 2, kFrame = 3, kMuted = 4,
                                 kLegendBg = 5, kSeries0 = 6;
constexpr int kNumPalette = static_cast<int>(kPalette.size());

// The Cairo driver works at 72 dpi: one pixel is one point.
constexpr double kMmPerPx = 25.4 / 72.0;
// Text widths, in PLplot character heights, for margins and fitting: Pango sets the font size
// in points at 96 dpi, so its em is 4/3 of the character height; the advances are those of
// DejaVu Sans, the usual "sans".
double text_width(const std::string& s) {
  double em = 0;
  for (unsigned char c : s) {
    if (c >= 0x80 && c < 0xC0) continue;  // UTF-8 continuation byte
    if (c >= '0' && c <= '9')
      em += 0.636;
    else if (c == '.' || c == ',' || c == ' ' || c == ':' || c == ';' || c == '|' || c == 'i' ||
             c == 'l' || c == 'j' || c == '\'' || c == '!')
      em += 0.3;
    else if (c == '-' || c == '(' || c == ')' || c == '[' || c == ']' || c == 'f' || c == 't' ||
             c == 'r')
      em += 0.4;
    else if (c == '+' || c == '=' || c == '<' || c == '>' || c == 'm' || c == 'w' || c == 'M' ||
             c == 'W')
      em += 0.85;
    else if (c >= 'A' && c <= 'Z')
      em += 0.7;
    else
      em += 0.62;
  }
  return em * 4.0 / 3.0;
}

// Marker glyphs (drawn as text, so they are as crisp as the labels), one per series in turn.
constexpr const char* kMarkers[] = {"●", "■", "▲", "◆", "▼"};
constexpr int kNumMarkers = 5;
// width of a "10^-2" label on a log axis, in character heights
constexpr double kLogTickWidth = 3.2;

// viridis at 9 evenly spaced stops
constexpr Rgb kViridis[] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},
                            {44, 114, 142}, {33, 144, 140}, {39, 173, 129},
                            {93, 200, 99},  {170, 220, 50}, {253, 231, 37}};

// User text is literal: '#' starts PLplot's escape sequences, "##" is a plain '#'.
std::string literal(const std::string& s) {
  std::string out;
  for (char c : s) {
    out += c;
    if (c == '#') out += '#';
  }
  return out;
}

// ---- ticks ------------------------------------------------------------------------------

struct Ticks {
  double step = 1;
  int prec = 0;          // digits after the point
  bool sci = false;      // %g instead of fixed point
  double max_width = 1;  // longest label, in character heights
};

std::string format_tick(double v, const Ticks& t) {
  if (std::abs(v) < t.step * 1e-9) v = 0;  // no "-0"
  char buf[64];
  if (t.sci)
    std::snprintf(buf, sizeof buf, "%.3g", v);
  else
    std::snprintf(buf, sizeof buf, "%.*f", t.prec, v);
  return buf;
}

// A 1-2-5 step giving about `target` intervals over [lo, hi].
Ticks make_ticks(double lo, double hi, double target) {
  Ticks t;
  const double range = std::abs(hi - lo);
  const double raw = range / std::max(1.0, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  t.step = (f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10) * mag;
  t.prec = std::max(0, -static_cast<int>(std::floor(std::log10(t.step) + 1e-9)));
  const double big = std::max(std::abs(lo), std::abs(hi));
  t.sci = big >= 1e6 || t.prec > 5;
  const double a = std::min(lo, hi), b = std::max(lo, hi);
  t.max_width = 0.85;
  for (double v = std::ceil(a / t.step) * t.step; v <= b + t.step * 1e-9; v += t.step)
    t.max_width = std::max(t.max_width, text_width(format_tick(v, t)));
  return t;
}

// Labels for the linear axes, formatted with the precision of their ticks.
struct LabelData {
  Ticks x, y;
};

void label_func(PLINT axis, PLFLT value, char* out, PLINT len, PLPointer data) {
  const auto* d = static_cast<const LabelData*>(data);
  const std::string s = format_tick(value, axis == PL_Y_AXIS ? d->y : d->x);
  std::snprintf(out, static_cast<std::size_t>(len), "%s", s.c_str());
}

// ---- ranges -----------------------------------------------------------------------------

struct Range {
  double lo = 0, hi = 1;
};

// [lo, hi] of the finite values, widened by 5 % each side; a single value gets a unit span.
Range data_range(double lo, double hi) {
  if (!(lo <= hi)) return {0, 1};
  double span = hi - lo;
  if (span <= std::abs(hi) * 1e-12 || span == 0) {
    const double half = std::max(0.5, std::abs(hi) * 0.05);
    return {lo - half, hi + half};
  }
  return {lo - 0.05 * span, hi + 0.05 * span};
}

Range given_range(const std::pair<double, double>& r, bool log, const char* which,
                  const std::string& title) {
  double lo = r.first, hi = r.second;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi) || (log && lo <= 0))
    throw std::invalid_argument("plot '" + title + "': empty or invalid " + which + " range [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  if (log) return {std::log10(lo), std::log10(hi)};
  return {lo, hi};
}

// ---- one PLplot stream drawing into memory -------------------------------------------------

class Figure {
 public:
  Figure(int width, int height, int nx, int ny)
      : width_(width), height_(height), rgb_(static_cast<std::size_t>(width) * height * 3, 255) {
    prepare_plplot();
    pl_ = std::make_unique<plstream>();
    // PLplot aborts report here instead of on stderr
    pl_->sError(&errcode_, errmsg_);
    pl_->sdev("memcairo");
    pl_->smem(width, height, rgb_.data());
    PLINT r[kSeries0 + kNumPalette], g[kSeries0 + kNumPalette], b[kSeries0 + kNumPalette];
    const Rgb fixed[kSeries0] = {{255, 255, 255}, {34, 34, 34},    {222, 222, 222},
                                 {160, 160, 160}, {120, 120, 120}, {255, 255, 255}};
    for (int i = 0; i < kSeries0 + kNumPalette; ++i) {
      const Rgb c = i < kSeries0 ? fixed[i] : kPalette[i - kSeries0];
      r[i] = c.r, g[i] = c.g, b[i] = c.b;
    }
    pl_->scmap0(r, g, b, kSeries0 + kNumPalette);
    PLINT r1[256], g1[256], b1[256];
    for (int i = 0; i < 256; ++i) {
      const double s = i / 255.0 * 8;
      const int k = std::min(7, static_cast<int>(s));
      const double f = s - k;
      auto mix = [&](std::uint8_t a, std::uint8_t c) {
        return static_cast<PLINT>(std::lround(a + (c - a) * f));
      };
      r1[i] = mix(kViridis[k].r, kViridis[k + 1].r);
      g1[i] = mix(kViridis[k].g, kViridis[k + 1].g);
      b1[i] = mix(kViridis[k].b, kViridis[k + 1].b);
    }
    pl_->scmap1(r1, g1, b1, 256);
    pl_->ssub(nx, ny);
    pl_->init();
    pl_->scol0a(kLegendBg, 255, 255, 255, 0.85);
    // character height in px from the size of a subpage
    const double sub = std::min(static_cast<double>(width) / nx, static_cast<double>(height) / ny);
    char_px_ = std::clamp(sub * 0.03, 10.0, 24.0);
    pl_->schr(char_px_ * kMmPerPx, 1.0);
    line_width_ = std::max(1.5, char_px_ / 8.0);
    pl_->slabelfunc(label_func, &tick_format_);
    check();
  }

  // How the linear axes drawn next label their ticks.
  void tick_format(const Ticks& x, const Ticks& y) { tick_format_ = {x, y}; }

  plstream& pl() { return *pl_; }
  double char_mm() const { return char_px_ * kMmPerPx; }
  double line_width() const { return line_width_; }
  int width() const { return width_; }
  int height() const { return height_; }

  void check() {
    if (errcode_ != 0) {
      std::string msg = errmsg_;
      const auto a = msg.find_first_not_of(" \n"), b = msg.find_last_not_of(" \n");
      throw std::runtime_error("PLplot: " +
                               (a == std::string::npos ? "error" : msg.substr(a, b - a + 1)));
    }
  }

  // Ends the stream (the device copies the page into rgb_) and encodes it.
  std::vector<uchar> finish() {
    check();
    pl_.reset();
    cv::Mat rgb(height_, width_, CV_8UC3, rgb_.data()), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    std::vector<uchar> png;
    if (!cv::imencode(".png", bgr, png)) throw std::runtime_error("PNG encoding failed");
    return png;
  }

 private:
  int width_, height_;
  double char_px_ = 12, line_width_ = 1.5;
  PLINT errcode_ = 0;
  char errmsg_[1024] = {};
  LabelData tick_format_;
  std::vector<unsigned char> rgb_;
  std::unique_ptr<plstream> pl_;  // last: ends before the buffers it writes to go away
};

// Opened before drawing so an unwritable path fails fast; removed again unless the figure got
// written completely.
class OutFile {
 public:
  explicit OutFile(const std::string& path) : path_(path) {
    if (path.empty()) throw std::runtime_error("cannot write figure: empty path");
    out_.open(path, std::ios::binary | std::ios::trunc);
    if (!out_) fail();
  }
  OutFile(const OutFile&) = delete;
  OutFile& operator=(const OutFile&) = delete;
  ~OutFile() {
    if (done_) return;
    out_.close();
    std::remove(path_.c_str());
  }
  void write(const std::vector<uchar>& bytes) {
    out_.write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
    out_.close();
    if (!out_) fail();
    done_ = true;
  }

 private:
  [[noreturn]] void fail() const {
    const int e = errno;
    throw std::runtime_error("cannot write figure '" + path_ + "'" +
                             (e != 0 ? std::string(": ") + std::strerror(e) : std::string()));
  }
  std::string path_;
  std::ofstream out_;
  bool done_ = false;
};

void check_size(int width, int height) {
  if (width < 1 || height < 1 || width > 20000 || height > 20000)
    throw std::invalid_argument("figure size " + std::to_string(width) + " x " +
                                std::to_string(height) + " px is out of range 1..20000");
}

// ---- panels -----------------------------------------------------------------------------

struct Margins {
  double left, right, bottom, top;  // mm
};

// Sets the viewport inside the current subpage, leaving `m` around it (cut down on tiny
// figures, so the plot keeps some room); returns its size in mm.
std::pair<double, double> set_viewport(plstream& pl, Margins& m) {
  PLFLT sx0, sx1, sy0, sy1;
  pl.gspa(sx0, sx1, sy0, sy1);
  const double sw = sx1 - sx0, sh = sy1 - sy0;
  m.left = std::min(m.left, 0.4 * sw), m.right = std::min(m.right, 0.3 * sw);
  m.bottom = std::min(m.bottom, 0.35 * sh), m.top = std::min(m.top, 0.2 * sh);
  pl.vpor(m.left / sw, 1 - m.right / sw, m.bottom / sh, 1 - m.top / sh);
  return {sw - m.left - m.right, sh - m.bottom - m.top};
}

// Widens one range so one unit is as long on x as on y.
void equalise(Range& x, Range& y, double w_mm, double h_mm) {
  const double ux = (x.hi - x.lo) / w_mm, uy = (y.hi - y.lo) / h_mm;
  if (ux < uy) {
    const double c = 0.5 * (x.lo + x.hi), half = 0.5 * uy * w_mm;
    x = {c - half, c + half};
  } else {
    const double c = 0.5 * (y.lo + y.hi), half = 0.5 * ux * h_mm;
    y = {c - half, c + half};
  }
}

struct Pt {
  double x, y;
};

// The finite points of a series in plot coordinates (log10 y on a log axis), split where
// the data has gaps.
std::vector<std::vector<Pt>> runs_of(const Series& s, bool log_y) {
  std::vector<std::vector<Pt>> runs(1);
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    double x = s.x[i], y = s.y[i];
    if (log_y) y = y > 0 ? std::log10(y) : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(x) && std::isfinite(y)) {
      runs.back().push_back({x, y});
    } else if (!runs.back().empty()) {
      runs.emplace_back();
    }
  }
  if (runs.back().empty()) runs.pop_back();
  return runs;
}

struct Drawn {
  const Series* s;
  std::vector<std::vector<Pt>> runs;
  PLINT color;
  const char* marker;
};

// The inside corner for the legend that hides the fewest data points.
PLINT legend_corner(const std::vector<Drawn>& drawn, const Range& x, const Range& y, double fw,
                    double fh) {
  const PLINT corners[4] = {PL_POSITION_TOP | PL_POSITION_RIGHT, PL_POSITION_TOP | PL_POSITION_LEFT,
                            PL_POSITION_BOTTOM | PL_POSITION_RIGHT,
                            PL_POSITION_BOTTOM | PL_POSITION_LEFT};
  int count[4] = {0, 0, 0, 0};
  auto add = [&](double px, double py) {
    const double u = (px - x.lo) / (x.hi - x.lo), v = (py - y.lo) / (y.hi - y.lo);
    const bool right = u > 1 - fw, left = u<fw, top = v> 1 - fh, bottom = v < fh;
    if (top && right) ++count[0];
    if (top && left) ++count[1];
    if (bottom && right) ++count[2];
    if (bottom && left) ++count[3];
  };
  for (const auto& d : drawn)
    for (const auto& run : d.runs)
      for (std::size_t i = 0; i < run.size(); ++i) {
        add(run[i].x, run[i].y);
        if (i + 1 < run.size() && d.s->style != Series::Style::Points)
          for (int k = 1; k < 8; ++k)  // lines hide the legend too, not only their vertices
            add(run[i].x + (run[i + 1].x - run[i].x) * k / 8.0,
                run[i].y + (run[i + 1].y - run[i].y) * k / 8.0);
      }
  return corners[std::min_element(count, count + 4) - count];
}

void no_data(Figure& f, const Range& x, const Range& y) {
  plstream& pl = f.pl();
  pl.col0(kMuted);
  pl.schr(0, 1.6);
  pl.ptex(0.5 * (x.lo + x.hi), 0.5 * (y.lo + y.hi), 1, 0, 0.5, "no data");
  pl.schr(0, 1.0);
  pl.col0(kInk);
}

// The text around a viewport, in character heights. PLplot's character height is about the
// height of a capital; text is placed by the middle of its capitals.
struct Frame {
  std::string title, xlabel, ylabel;
  double ytick_width = 1;  // widest y tick label
  double xtick_width = 1;  // widest x tick label (the last one overhangs the right edge)

  // y tick labels end 0.5 from the axis; the y label (rotated, descenders towards the axis)
  // sits clear of them
  double ylabel_disp() const { return ytick_width + 1.8; }
  Margins margins(double ch, double extra_right = 0) const {
    Margins m;
    m.left = (ylabel.empty() ? ytick_width + 1.0 : ylabel_disp() + 0.9) * ch;
    m.bottom = (xlabel.empty() ? 2.6 : 4.3) * ch;
    m.top = (title.empty() ? 1.0 : 2.5) * ch;
    m.right = (extra_right > 0 ? extra_right : std::max(1.0, 0.5 * xtick_width + 0.4)) * ch;
    return m;
  }

  // Draws the labels, shrunk where they would not fit (sizes in mm; `m` as set_viewport used).
  void draw(Figure& f, double vp_w, double vp_h, const Margins& m) const {
    plstream& pl = f.pl();
    const double ch = f.char_mm();
    auto fit = [&](const std::string& s, double scale, double room_mm) {
      const double w = text_width(s) * scale * ch;
      return w > room_mm ? std::max(0.5, scale * room_mm / w) : scale;
    };
    pl.col0(kInk);
    if (!xlabel.empty()) {
      pl.schr(0, fit(xlabel, 1.0, vp_w + 4 * ch));
      pl.mtex("b", 3.1, 0.5, 0.5, literal(xlabel).c_str());
    }
    if (!ylabel.empty()) {
      pl.schr(0, fit(ylabel, 1.0, vp_h + 2 * ch));
      pl.mtex("l", ylabel_disp(), 0.5, 0.5, literal(ylabel).c_str());
    }
    if (!title.empty()) {
      // centred over the plot: the nearer subpage edge limits it
      pl.schr(0, fit(title, 1.15, 0.96 * (vp_w + 2 * std::min(m.left, m.right))));
      pl.mtex("t", 1.3, 0.5, 0.5, literal(title).c_str());
    }
    pl.schr(0, 1.0);
  }
};

// Grid, frame, ticks and numeric labels for the current window.
void axes(Figure& f, const Ticks& xt, const Ticks& yt, bool log_y) {
  plstream& pl = f.pl();
  f.tick_format(xt, yt);
  pl.width(std::max(1.0, f.line_width() * 0.5));
  pl.col0(kGrid);
  if (log_y)
    pl.box("g", xt.step, 0, "gl", 0, 0);
  else
    pl.box("g", xt.step, 0, "g", yt.step, 0);
  pl.col0(kInk);
  pl.width(std::max(1.0, f.line_width() * 0.6));
  if (log_y)
    pl.box("bcnsto", xt.step, 0, "bcnstvl", 0, 0);
  else
    pl.box("bcnsto", xt.step, 0, "bcnstvo", yt.step, 0);
}

void draw_panel(Figure& f, const Panel& p) {
  plstream& pl = f.pl();
  pl.adv(0);

  // colours: explicit ones first so auto colours avoid them
  std::vector<Drawn> drawn;
  std::vector<bool> used(kNumPalette, false);
  for (const auto& s : p.series)
    if (s.color >= 0) used[s.color % kNumPalette] = true;
  int next_auto = 0, marker = 0;
  for (const auto& s : p.series) {
    auto runs = runs_of(s, p.log_y);
    if (runs.empty()) continue;
    int c;
    if (s.color >= 0) {
      c = s.color % kNumPalette;
    } else {
      int tries = 0;
      while (used[next_auto % kNumPalette] && tries++ < kNumPalette) ++next_auto;
      c = next_auto++ % kNumPalette;
      used[c] = true;
    }
    const char* m = s.style == Series::Style::Line ? "" : kMarkers[marker++ % kNumMarkers];
    drawn.push_back({&s, std::move(runs), kSeries0 + c, m});
  }

  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& d : drawn)
    for (const auto& run : d.runs)
      for (const Pt& q : run) {
        xlo = std::min(xlo, q.x), xhi = std::max(xhi, q.x);
        ylo = std::min(ylo, q.y), yhi = std::max(yhi, q.y);
      }
  const bool empty = drawn.empty();
  Range x = p.xrange ? given_range(*p.xrange, false, "x", p.title)
                     : (empty ? Range{0, 1} : data_range(xlo, xhi));
  Range y = p.yrange ? given_range(*p.yrange, p.log_y, "y", p.title)
                     : (empty ? (p.log_y ? Range{0, 1} : Range{0, 1}) : data_range(ylo, yhi));

  // Margins depend on the y tick labels, which depend on the range, which (equal axes)
  // depends on the margins: two rounds settle it.
  const double ch = f.char_mm();
  Frame frame{p.title, p.xlabel, p.ylabel};
  Ticks xt, yt;
  Range xr = x, yr = y;
  double w = 0, h = 0;
  Margins margins{};
  for (int round = 0; round < 2; ++round) {
    frame.ytick_width = p.log_y ? kLogTickWidth : yt.max_width;
    frame.xtick_width = xt.max_width;
    margins = frame.margins(ch);
    std::tie(w, h) = set_viewport(pl, margins);
    xr = x, yr = y;
    if (p.equal_axes && !p.log_y) equalise(xr, yr, w, h);
    xt = make_ticks(xr.lo, xr.hi, w / (ch * std::max(5.0, xt.max_width + 2.5)));
    yt = make_ticks(yr.lo, yr.hi, h / (ch * 3.5));
  }
  pl.wind(xr.lo, xr.hi, yr.lo, yr.hi);
  f.check();

  axes(f, xt, yt, p.log_y);

  for (const auto& d : drawn) {
    pl.col0(d.color);
    pl.width(f.line_width());
    pl.lsty(1);
    if (d.s->style != Series::Style::Points)
      for (const auto& run : d.runs) {
        std::vector<PLFLT> xs, ys;
        for (const Pt& q : run) xs.push_back(q.x), ys.push_back(q.y);
        pl.line(static_cast<PLINT>(xs.size()), xs.data(), ys.data());
      }
    if (d.s->style != Series::Style::Line) {
      std::vector<PLFLT> xs, ys;
      for (const auto& run : d.runs)
        for (const Pt& q : run)
          if (q.x >= std::min(xr.lo, xr.hi) && q.x <= std::max(xr.lo, xr.hi) &&
              q.y >= std::min(yr.lo, yr.hi) && q.y <= std::max(yr.lo, yr.hi))
            xs.push_back(q.x), ys.push_back(q.y);
      pl.schr(0, 0.75);
      if (!xs.empty()) pl.string(static_cast<PLINT>(xs.size()), xs.data(), ys.data(), d.marker);
      pl.schr(0, 1.0);
    }
  }
  f.check();

  // legend for the labelled series
  std::vector<PLINT> opts, text_colors, colors, styles, numbers, box_colors, box_patterns;
  std::vector<PLFLT> widths, scales, box_scales, box_widths;
  std::vector<const char*> texts, symbols;
  std::vector<std::string> escaped;
  escaped.reserve(drawn.size());  // no reallocation: texts points into it
  double widest = 0;
  for (const auto& d : drawn) {
    if (d.s->label.empty()) continue;
    const auto st = d.s->style;
    opts.push_back(st == Series::Style::Line     ? PL_LEGEND_LINE
                   : st == Series::Style::Points ? PL_LEGEND_SYMBOL
                                                 : PL_LEGEND_LINE | PL_LEGEND_SYMBOL);
    text_colors.push_back(kInk);
    texts.push_back(escaped.emplace_back(literal(d.s->label)).c_str());
    colors.push_back(d.color);
    styles.push_back(1);
    widths.push_back(f.line_width());
    scales.push_back(0.75);
    numbers.push_back(1);
    symbols.push_back(d.marker);
    box_colors.push_back(0), box_patterns.push_back(0), box_scales.push_back(0),
        box_widths.push_back(0);
    widest = std::max(widest, text_width(d.s->label));
  }
  if (!texts.empty()) {
    PLFLT vx0, vx1, vy0, vy1;
    pl.gvpd(vx0, vx1, vy0, vy1);
    const double vw = (vx1 - vx0) * f.width() * kMmPerPx, vh = (vy1 - vy0) * f.height() * kMmPerPx;
    const double plot_width = std::min(0.12, 3.0 * ch / vw);
    // text shrinks (not below 0.6) to keep the legend within 55 % x 90 % of the plot
    const double n = static_cast<double>(texts.size());
    const double scale = std::clamp(std::min((0.55 * vw / ch - plot_width * vw / ch - 1.8) / widest,
                                             0.9 * vh / ch / (n * 1.8 + 0.6)),
                                    0.6, 0.9);
    const double fw = plot_width + (1.8 + scale * widest) * ch / vw;
    const double fh = (n * 1.8 + 0.6) * scale * ch / vh;
    const PLINT pos = PL_POSITION_INSIDE | PL_POSITION_VIEWPORT |
                      legend_corner(drawn, xr, yr, fw + 0.02, fh + 0.03);
    PLFLT lw, lh;
    pl.legend(&lw, &lh, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, pos, 0.015, 0.02, plot_width,
              kLegendBg, kFrame, 1, 0, 0, static_cast<PLINT>(texts.size()), opts.data(), 0.8, scale,
              1.8, 0.0, text_colors.data(), texts.data(), box_colors.data(), box_patterns.data(),
              box_scales.data(), box_widths.data(), colors.data(), styles.data(), widths.data(),
              colors.data(), scales.data(), numbers.data(), symbols.data());
    f.check();
  }

  if (empty) no_data(f, xr, yr);
  frame.draw(f, w, h, margins);
  f.check();
}

}  // namespace

void write_png(const std::string& path, const std::vector<Panel>& panels, int width, int height,
               int rows) {
  check_size(width, height);
  if (rows < 1) throw std::invalid_argument("plot rows must be >= 1, got " + std::to_string(rows));
  for (const auto& p : panels) {
    if (p.xrange) given_range(*p.xrange, false, "x", p.title);  // throw before the file opens
    if (p.yrange) given_range(*p.yrange, p.log_y, "y", p.title);
    for (const auto& s : p.series)
      if (s.x.size() != s.y.size())
        throw std::invalid_argument("plot '" + p.title + "': series '" + s.label + "' has " +
                                    std::to_string(s.x.size()) + " x but " +
                                    std::to_string(s.y.size()) + " y values");
  }
  const std::vector<Panel> placeholder(1);
  const auto& list = panels.empty() ? placeholder : panels;
  const int n = static_cast<int>(list.size());
  const int ny = std::min(rows, n), nx = (n + ny - 1) / ny;

  OutFile out(path);
  std::vector<uchar> png;
  {
    std::lock_guard lock(plplot_mutex());
    Figure f(width, height, nx, ny);
    for (const auto& p : list) draw_panel(f, p);
    png = f.finish();
  }
  out.write(png);
}

void write_heatmap_png(const std::string& path, const Heatmap& map, int width, int height) {
  check_size(width, height);
  const std::string name = "heat map '" + map.title + "'";
  if (map.cols < 0 || map.rows < 0) throw std::invalid_argument(name + ": negative cell count");
  if (map.values.size() != static_cast<std::size_t>(map.cols) * map.rows)
    throw std::invalid_argument(name + ": " + std::to_string(map.values.size()) + " values for " +
                                std::to_string(map.cols) + " x " + std::to_string(map.rows) +
                                " cells");
  if (!std::isfinite(map.x0) || !std::isfinite(map.y0) || !std::isfinite(map.dx) ||
      !std::isfinite(map.dy) || map.dx == 0 || map.dy == 0)
    throw std::invalid_argument(name + ": cell origin and size must be finite and non-zero");

  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (double v : map.values)
    if (std::isfinite(v)) vmin = std::min(vmin, v), vmax = std::max(vmax, v);
  const bool empty = !(vmin <= vmax);
  if (empty) vmin = 0, vmax = 1;
  if (vmax - vmin <= std::abs(vmax) * 1e-12) {
    const double half = std::max(0.5, std::abs(vmax) * 0.05);
    vmin -= half, vmax += half;
  }

  // an empty map still gets axes of one cell
  const int cols = std::max(map.cols, 1), rows = std::max(map.rows, 1);
  const Range x{map.x0, map.x0 + cols * map.dx}, y{map.y0, map.y0 + rows * map.dy};

  OutFile out(path);
  std::vector<uchar> png;
  {
    std::lock_guard lock(plplot_mutex());
    Figure f(width, height, 1, 1);
    plstream& pl = f.pl();
    pl.adv(0);
    const double ch = f.char_mm();
    const Ticks ct = make_ticks(vmin, vmax, 6);
    Frame frame{map.title, map.xlabel, map.ylabel};
    // right of the map: gap, colour bar, its tick labels, its label (rotated, descenders out)
    const double gap = 1.2, bar = 1.4;
    const double cb_label_disp = ct.max_width + 1.5;
    const double right =
        gap + bar + (map.colorbar_label.empty() ? ct.max_width + 0.9 : cb_label_disp + 1.2);
    Ticks xt, yt;
    double w = 0, h = 0;
    Margins margins{};
    for (int round = 0; round < 2; ++round) {
      frame.ytick_width = yt.max_width;
      frame.xtick_width = xt.max_width;
      margins = frame.margins(ch, right);
      std::tie(w, h) = set_viewport(pl, margins);
      xt = make_ticks(x.lo, x.hi, w / (ch * std::max(5.0, xt.max_width + 2.5)));
      yt = make_ticks(y.lo, y.hi, h / (ch * 3.5));
    }
    pl.wind(x.lo, x.hi, y.lo, y.hi);
    f.check();

    // cells
    for (int j = 0; j < map.rows; ++j)
      for (int i = 0; i < map.cols; ++i) {
        const double v = map.values[static_cast<std::size_t>(j) * map.cols + i];
        if (!std::isfinite(v)) continue;
        pl.col1((v - vmin) / (vmax - vmin));
        const PLFLT xs[4] = {map.x0 + i * map.dx, map.x0 + (i + 1) * map.dx,
                             map.x0 + (i + 1) * map.dx, map.x0 + i * map.dx};
        const PLFLT ys[4] = {map.y0 + j * map.dy, map.y0 + j * map.dy, map.y0 + (j + 1) * map.dy,
                             map.y0 + (j + 1) * map.dy};
        pl.fill(4, xs, ys);
      }
    // cell borders, where cells are big enough to show them
    PLFLT vx0, vx1, vy0, vy1;
    pl.gvpd(vx0, vx1, vy0, vy1);
    if (map.cols > 0 && map.rows > 0 && (vx1 - vx0) * f.width() / cols >= 6 &&
        (vy1 - vy0) * f.height() / rows >= 6) {
      pl.col0(kGrid);
      pl.width(1.0);
      for (int i = 1; i < cols; ++i) pl.join(x.lo + i * map.dx, y.lo, x.lo + i * map.dx, y.hi);
      for (int j = 1; j < rows; ++j) pl.join(x.lo, y.lo + j * map.dy, x.hi, y.lo + j * map.dy);
    }
    f.tick_format(xt, yt);
    pl.col0(kInk);
    pl.width(std::max(1.0, f.line_width() * 0.6));
    pl.box("bcnsto", xt.step, 0, "bcnstvo", yt.step, 0);
    if (empty) no_data(f, x, y);
    PLFLT sx0, sx1, sy0, sy1;
    pl.gspa(sx0, sx1, sy0, sy1);
    const double sw = sx1 - sx0;
    frame.draw(f, w, h, margins);
    f.check();

    // colour bar: 256 slices of the colour map over [vmin, vmax]; none without data
    if (!empty) {
      const double bx0 = vx1 + gap * ch / sw, bx1 = bx0 + bar * ch / sw;
      pl.vpor(bx0, bx1, vy0, vy1);  // the subpage is the page here
      pl.wind(0, 1, vmin, vmax);
      for (int k = 0; k < 256; ++k) {
        const double a = vmin + (vmax - vmin) * k / 256.0,
                     b = vmin + (vmax - vmin) * (k + 1) / 256.0;
        const PLFLT xs[4] = {0, 1, 1, 0}, ys[4] = {a, a, b, b};
        pl.col1((k + 0.5) / 256.0);
        pl.fill(4, xs, ys);
      }
      f.tick_format(xt, ct);
      pl.col0(kInk);
      pl.box("bc", 0, 0, "bcmtvo", ct.step, 0);
      if (!map.colorbar_label.empty()) {
        const double fits = (h + 2 * ch) / (text_width(map.colorbar_label) * ch);
        pl.schr(0, std::clamp(fits, 0.5, 1.0));
        pl.mtex("r", cb_label_disp, 0.5, 0.5, literal(map.colorbar_label).c_str());
        pl.schr(0, 1.0);
      }
    }
    png = f.finish();
  }
  out.write(png);
}

}  // namespace calfree::plot
