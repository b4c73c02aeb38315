#include <calfree/vision/detector.hpp>
#include <calfree/vision/live_view.hpp>

#include <dlfcn.h>
#include <spdlog/spdlog.h>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace calfree::vision {

namespace {

bool env_set(const char* name) {
  const char* v = std::getenv(name);
  return v && *v;
}

// Asks the X server named by DISPLAY whether it answers, through libX11 loaded at run time (no
// link dependency). The GUI toolkit aborts the process when it cannot connect, so look first.
bool x_display_answers() {
  void* x11 = dlopen("libX11.so.6", RTLD_LAZY | RTLD_LOCAL);
  if (!x11) return true;  // cannot check; let the toolkit try
  using Open = void* (*)(const char*);
  using Close = int (*)(void*);
  auto open = reinterpret_cast<Open>(dlsym(x11, "XOpenDisplay"));
  auto close = reinterpret_cast<Close>(dlsym(x11, "XCloseDisplay"));
  bool ok = true;
  if (open && close) {
    void* d = open(nullptr);
    ok = d != nullptr;
    if (d) close(d);
  }
  dlclose(x11);
  return ok;
}

const cv::Scalar kGrid(90, 90, 90), kTipCell(0, 200, 255), kTip(80, 255, 80), kTarget(255, 80, 255),
    kText(240, 240, 240);

void draw_camera(cv::Mat& canvas, const CameraModel& cam, const Grid& grid, int c,
                 const CameraView& v, int scale) {
  const double s = scale;
  auto pt = [&](const Vec2& p) { return cv::Point2d(p.x() * s, p.y() * s); };
  // the grid: cells centred on the tip, so lines run half a cell either side of it
  if (v.tip.visible) {
    const double cw = grid.cell_width(c), ch = grid.cell_height(c);
    for (double u = std::fmod(v.tip.px.x() + 0.5 * cw, cw); u < cam.width; u += cw)
      cv::line(canvas, pt({u, 0}), pt({u, double(cam.height)}), kGrid, 1);
    for (double y = std::fmod(v.tip.px.y() + 0.5 * ch, ch); y < cam.height; y += ch)
      cv::line(canvas, pt({0, y}), pt({double(cam.width), y}), kGrid, 1);
    cv::rectangle(canvas, pt(v.tip.px - Vec2(0.5 * cw, 0.5 * ch)),
                  pt(v.tip.px + Vec2(0.5 * cw, 0.5 * ch)), kTipCell, 1);
    cv::drawMarker(canvas, pt(v.tip.px), kTip, cv::MARKER_CROSS, 12, 2);
  }
  if (v.target.visible) cv::circle(canvas, pt(v.target.px), 8, kTarget, 2);
  char line[160];
  if (v.tip.visible && v.target.visible) {
    cv::line(canvas, pt(v.tip.px), pt(v.target.px), kTarget, 1);
    const auto cell = grid.cell(c, v.tip.px, v.target.px);
    std::snprintf(line, sizeof line, "%c  cell (%d, %d)  d%d = %.1f px", "AB"[c], cell[0], cell[1],
                  c + 1, (v.target.px - v.tip.px).norm());
  } else {
    std::snprintf(line, sizeof line, "%c  %s%s", "AB"[c], v.tip.visible ? "" : "no tip  ",
                  v.target.visible ? "" : "no target");
  }
  cv::putText(canvas, line, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kText, 1, cv::LINE_AA);
}

}  // namespace

bool LiveView::display_available(std::string* why) {
  if (!env_set("DISPLAY") && !env_set("WAYLAND_DISPLAY")) {
    if (why) *why = "no display (DISPLAY is not set)";
    return false;
  }
  if (env_set("DISPLAY") && !env_set("WAYLAND_DISPLAY") && !x_display_answers()) {
    if (why) *why = std::string("the X display '") + std::getenv("DISPLAY") + "' does not answer";
    return false;
  }
  return true;
}

LiveView::LiveView(const CameraRig& rig, std::string title) : rig_(rig), title_(std::move(title)) {
  std::string why;
  if (!display_available(&why)) {
    spdlog::warn("live view: {}; no window is shown", why);
    return;
  }
  cv::namedWindow(title_, cv::WINDOW_AUTOSIZE);
  active_ = true;
}

LiveView::~LiveView() {
  if (active_) {
    cv::destroyWindow(title_);
    cv::waitKey(1);
  }
}

cv::Mat LiveView::compose(const CameraRig& rig, const std::array<Image, 2>* images,
                          const Observation& obs, int scale) {
  scale = std::max(1, scale);
  const Grid grid(rig);
  const int gap = 8, footer = 28;
  const int w0 = rig.cameras[0].width * scale, w1 = rig.cameras[1].width * scale;
  const int h = std::max(rig.cameras[0].height, rig.cameras[1].height) * scale;
  cv::Mat out(h + footer, w0 + gap + w1, CV_8UC3, cv::Scalar(30, 30, 30));
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = rig.cameras[c];
    cv::Mat roi = out(cv::Rect(c == 0 ? 0 : w0 + gap, 0, cam.width * scale, cam.height * scale));
    const Image* img = images ? &(*images)[c] : nullptr;
    if (img && !img->empty() && img->width == cam.width && img->height == cam.height)
      cv::resize(as_mat(*img), roi, roi.size(), 0, 0, cv::INTER_NEAREST);
    else
      roi.setTo(cv::Scalar(20, 20, 24));
    draw_camera(roi, cam, grid, c, obs.cameras[c], scale);
  }
  char line[200];
  if (obs.complete()) {
    const Key k = grid.key(obs.cameras[0].tip.px, obs.cameras[0].target.px, obs.cameras[1].tip.px,
                           obs.cameras[1].target.px);
    std::snprintf(line, sizeof line, "t = %.2f s   key (%d, %d | %d, %d)   J = d1 + d2 = %.1f px",
                  obs.time_s, k.ax, k.ay, k.bx, k.by, obs.J());
  } else {
    std::snprintf(line, sizeof line, "t = %.2f s   J undefined: a marker is not seen", obs.time_s);
  }
  cv::putText(out, line, {8, h + 19}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kText, 1, cv::LINE_AA);
  return out;
}

bool LiveView::show(const Vision& vision, const Observation& obs) {
  if (!active_) return true;
  std::array<Image, 2> images;
  const bool have = vision.last_images(images);
  return show(have ? &images : nullptr, obs);
}

bool LiveView::show(const std::array<Image, 2>* images, const Observation& obs) {
  if (!active_) return true;
  cv::imshow(title_, compose(rig_, images, obs));
  const int key = cv::waitKey(1);
  if (key == 27 || key == 'q' || cv::getWindowProperty(title_, cv::WND_PROP_VISIBLE) < 1) {
    cv::destroyWindow(title_);
    active_ = false;
    return false;
  }
  return true;
}

}  // namespace calfree::vision
