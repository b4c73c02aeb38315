// SceneRenderer: draws a SimScene's visual shapes from one camera, offscreen, with OSMesa
// (Mesa's software rasteriser; no display, no GPU).
//
// - One GL context per thread, made on the thread's first render (or renderer) and kept
//   current in it until the thread ends, bound to the buffer of the renderer that drew last
//   (binding is the costly part, so a thread that keeps to one renderer binds once). So a
//   renderer may move between threads (one at a time), and separate renderers may render in
//   separate threads at once.
// - The image matches CameraModel::project exactly: pinhole with the principal point at
//   (width/2, height/2), pixel (i, j) sampled at its centre (i + 0.5, j + 0.5), top row first.
// - Only what is on screen costs: shapes wholly outside the view are not drawn, and spheres and
//   cylinders are tessellated for their size on screen (RenderOptions::tessellation_px).
// - Simple shading: each shape's flat colour, lit by ambient light plus one point light at the
//   camera (so a sphere shades symmetrically about its line of sight and its blob centroid is
//   unbiased); no specular, no shadows, no anti-aliasing.
// - All GL calls go through OSMesaGetProcAddress, so the renderer works even when another GL
//   library (libGL, libOpenGL pulled in by a GUI toolkit) is loaded in the same process.
// - LP_NUM_THREADS: llvmpipe reads it once, when the first context of the process is created.
//   configure_process() sets it to "0" (rasterise in the calling thread) unless it is already
//   set: parallelism comes from one renderer per worker thread, and a 320 x 240 frame gains
//   nothing from rasteriser threads (bench/vision). Every constructor calls it (once per
//   process); a program that makes renderers in worker threads should call it first from its
//   main thread, since setenv races with getenv in other threads.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

namespace calfree::vision {

struct RenderOptions {
  float ambient = 0.6f;  // ambient light, 0..1; the point light at the camera adds 1 - ambient
  Eigen::Vector3f background{0.12f, 0.12f, 0.15f};  // clear colour, RGB 0..1
  double near_mm = 5;                               // near clipping plane, mm
  double far_mm = 20000;                            // far clipping plane, mm
  int sphere_slices = 48;  // tessellation at most: slices around; spheres use slices/2 stacks
  // tessellation per shape and frame: the fewest slices (of 8, 12, 16, 24, ...) whose outline
  // stays within this of the true one on screen, px, for the markers (roles tip_marker and
  // target); other shapes, which only occlude, within 1 px (or this, if larger)
  double tessellation_px = 0.1;
};

// A rectangle of pixels: columns [x0, x1), rows [y0, y1), row 0 the top one.
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// A frame that render_bgra() draws in boxes, again and again: it keeps the boxes it drew last,
// so the next frame clears those and not the whole buffer.
struct BoxedFrame {
  std::vector<std::uint8_t> bgra;  // width x height pixels of 4 bytes, B G R A, top row first
  int width = 0, height = 0;
  std::vector<PixelBox> drawn;  // the last frame's boxes (within the image, merged)
  bool clean = false;           // every pixel outside `drawn` is the background
};

// `out` becomes the B G R image of a width x height frame as render_bgra() draws it.
void bgra_to_image(const std::vector<std::uint8_t>& bgra, int width, int height, Image& out);

class SceneRenderer {
 public:
  // Creates the GL context. Throws BackendError when OSMesa cannot create one.
  explicit SceneRenderer(RenderOptions options = {});
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // Renders `shapes` (world frame, mm) as seen by `camera`, whose mount frame is at
  // `mount_in_world` (the camera itself is at mount_in_world * camera.mount). `out` becomes a
  // camera.width x camera.height BGR image, top row first.
  void render(const std::vector<VisualShape>& shapes, const CameraModel& camera,
              const Pose& mount_in_world, Image& out);
  // Same, for the scene's current shapes and mount pose.
  void render(const SimScene& scene, const CameraModel& camera, Image& out);
  // Same, into `bgra` (camera.width x camera.height pixels of 4 bytes, B G R A, top row first),
  // the format GL draws in: no conversion. The detector reads it as it is. Switching between
  // buffers makes the context current again (a few microseconds), so one buffer per camera
  // costs little.
  void render_bgra(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                   const Pose& mount_in_world, std::vector<std::uint8_t>& bgra);
  // Same, but only the pixels inside `boxes` are drawn, each exactly as in the whole frame (GL's
  // scissor test drops fragments, it does not move them), and every other pixel of
  // `frame.bgra` is the background colour; no boxes draw nothing but the background. Fill and
  // clearing are most of a frame's cost (the PA-10's floor alone is a quarter of it), so a few
  // small boxes cost far less; and a frame drawn in boxes before is cleared only in its old
  // boxes, as long as nothing else wrote to it.
  void render_bgra(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                   const Pose& mount_in_world, BoxedFrame& frame,
                   const std::vector<PixelBox>& boxes);

  // A box that holds every pixel `shape` can cover in `camera`'s image (its bounding sphere's,
  // 2 px wider on each side, within the image): nullopt when it is wholly outside the view,
  // the whole image when it reaches the near plane.
  std::optional<PixelBox> screen_box(const VisualShape& shape, const CameraModel& camera,
                                     const Pose& mount_in_world) const;
  // Every B G R pixel value a shape of colour `rgb` can take under this renderer's lighting:
  // no specular and no clamping, so a lit pixel is rgb times a factor from `ambient` (lit
  // edge-on) to 1 (facing the camera's light), rounded to 8 bits; the values 1 away in each
  // channel are included for rounding in the interpolation.
  std::vector<std::array<std::uint8_t, 3>> lit_bgr(const Eigen::Vector3f& rgb) const;

  const RenderOptions& options() const { return options_; }

  // Sets LP_NUM_THREADS=0 unless set (see above). Idempotent; call before starting threads.
  static void configure_process();

 private:
  // Draws into `bgra`: the whole frame, or (with `boxes`) only inside those boxes (within the
  // image, not overlapping), clearing the whole buffer, or with `stale` only those boxes and
  // `boxes` (the rest being the background already).
  void draw(const std::vector<VisualShape>& shapes, const CameraModel& camera,
            const Pose& mount_in_world, std::vector<std::uint8_t>& bgra,
            const std::vector<PixelBox>* boxes, const std::vector<PixelBox>* stale);
  struct Impl;
  RenderOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace calfree::vision
