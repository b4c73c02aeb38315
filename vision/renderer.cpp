#include <calfree/vision/renderer.hpp>

#include <GL/osmesa.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

namespace calfree::vision {
namespace {

// Every GL entry point the renderer uses, fetched from OSMesa itself (see the header).
#define CALFREE_GL_FUNCS(X) \
  X(glBegin)                \
  X(glEnd)                  \
  X(glNormal3d)             \
  X(glVertex3d)             \
  X(glViewport)             \
  X(glClearColor)           \
  X(glClear)                \
  X(glEnable)               \
  X(glDisable)              \
  X(glMatrixMode)           \
  X(glLoadIdentity)         \
  X(glLoadMatrixd)          \
  X(glFrustum)              \
  X(glLightfv)              \
  X(glLightModelfv)         \
  X(glColorMaterial)        \
  X(glColor3f)              \
  X(glFinish)               \
  X(glShadeModel)           \
  X(glGenLists)             \
  X(glNewList)              \
  X(glEndList)              \
  X(glCallList)             \
  X(glDeleteLists)          \
  X(glDepthFunc)            \
  X(glCullFace)             \
  X(glFrontFace)            \
  X(glScissor)              \
  X(glGetError)

struct Gl {
#define CALFREE_GL_MEMBER(name) decltype(&::name) name = nullptr;
  CALFREE_GL_FUNCS(CALFREE_GL_MEMBER)
#undef CALFREE_GL_MEMBER
};

const Gl& gl() {
  static const Gl table = [] {
    Gl t;
#define CALFREE_GL_LOAD(name)                                               \
  t.name = reinterpret_cast<decltype(t.name)>(OSMesaGetProcAddress(#name)); \
  if (!t.name) throw BackendError("OSMesa: no GL entry point " #name);
    CALFREE_GL_FUNCS(CALFREE_GL_LOAD)
#undef CALFREE_GL_LOAD
    return t;
  }();
  return table;
}

// A triangle soup with per-vertex normals, wound counter-clockwise seen from outside.
struct Mesh {
  std::vector<Vec3> pos, nrm;
  void tri(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& na, const Vec3& nb,
           const Vec3& nc, const Vec3& outward) {
    const bool flip = (b - a).cross(c - a).dot(outward) < 0;
    pos.insert(pos.end(), {a, flip ? c : b, flip ? b : c});
    nrm.insert(nrm.end(), {na, flip ? nc : nb, flip ? nb : nc});
  }
  void quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, const Vec3& n) {
    tri(a, b, c, n, n, n, n);
    tri(a, c, d, n, n, n, n);
  }
};

// Unit sphere, radius 1.
Mesh sphere_mesh(int slices) {
  const int stacks = std::max(4, slices / 2);
  auto at = [&](int i, int j) {
    const double th = M_PI * i / stacks, ph = 2 * M_PI * j / slices;
    return Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
  };
  Mesh m;
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      const Vec3 a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      const Vec3 mid = (a + b + c + d).normalized();
      if (i > 0) m.tri(a, b, d, a, b, d, mid);
      if (i + 1 < stacks) m.tri(b, c, d, b, c, d, mid);
    }
  return m;
}

// Unit cylinder: radius 1 around z, z in [-0.5, 0.5], with caps.
Mesh cylinder_mesh(int slices) {
  Mesh m;
  for (int j = 0; j < slices; ++j) {
    const double p0 = 2 * M_PI * j / slices, p1 = 2 * M_PI * (j + 1) / slices;
    const Vec3 r0(std::cos(p0), std::sin(p0), 0), r1(std::cos(p1), std::sin(p1), 0);
    const Vec3 lo(0, 0, -0.5), hi(0, 0, 0.5);
    const Vec3 mid = (r0 + r1).normalized();
    m.tri(r0 + lo, r1 + lo, r1 + hi, r0, r1, r1, mid);
    m.tri(r0 + lo, r1 + hi, r0 + hi, r0, r1, r0, mid);
    m.tri(hi, r0 + hi, r1 + hi, Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ());
    m.tri(lo, r1 + lo, r0 + lo, -Vec3::UnitZ(), -Vec3::UnitZ(), -Vec3::UnitZ(), -Vec3::UnitZ());
  }
  return m;
}

// Unit cube, [-0.5, 0.5]^3.
Mesh box_mesh() {
  Mesh m;
  for (int axis = 0; axis < 3; ++axis)
    for (double s : {-1.0, 1.0}) {
      Vec3 n = Vec3::Zero();
      n[axis] = s;
      const Vec3 u = Vec3::Unit((axis + 1) % 3), v = Vec3::Unit((axis + 2) % 3);
      const Vec3 c = 0.5 * n;
      m.quad(c + 0.5 * (-u - v), c + 0.5 * (u - v), c + 0.5 * (u + v), c + 0.5 * (-u + v), n);
    }
  return m;
}

}  // namespace

// llvmpipe reads LP_NUM_THREADS once, at the first context; a user's own setting wins.
void SceneRenderer::configure_process() {
  static std::once_flag once;
  std::call_once(once, [] { setenv("LP_NUM_THREADS", "0", /*overwrite=*/0); });
}

struct SceneRenderer::Impl {
  std::vector<std::uint8_t> bgra;  // render target: OSMesa (llvmpipe) cannot write 3-byte BGR
};

namespace {

unsigned compile(const Gl& g, const Mesh& mesh) {
  const unsigned list = g.glGenLists(1);
  g.glNewList(list, GL_COMPILE);
  g.glBegin(GL_TRIANGLES);
  for (std::size_t k = 0; k < mesh.pos.size(); ++k) {
    g.glNormal3d(mesh.nrm[k].x(), mesh.nrm[k].y(), mesh.nrm[k].z());
    g.glVertex3d(mesh.pos[k].x(), mesh.pos[k].y(), mesh.pos[k].z());
  }
  g.glEnd();
  g.glEndList();
  return list;
}

// The radius of a shape's round part (sphere, cylinder; 0 for a box), and of a sphere around its
// pose's origin that holds it: what the culling and the screen boxes bound a shape by.
double round_radius(const VisualShape& s) {
  return s.kind == VisualShape::Kind::Box ? 0 : std::max(s.size.x(), s.size.y());
}
double bounding_radius(const VisualShape& s) {
  return s.kind == VisualShape::Kind::Sphere ? s.size.x()
         : s.kind == VisualShape::Kind::Box  ? 0.5 * s.size.norm()
                                             : std::hypot(round_radius(s), 0.5 * s.size.z());
}

// The outline tolerance of shapes other than the markers, px.
constexpr double kOtherOutlinePx = 1.0;

// Slices for a round outline of `radius_px` on screen: the inscribed polygon's largest gap to
// the circle, r (1 - cos(pi / n)), within `tolerance_px`; from a short ladder of levels (few
// display lists), at most `max_slices`.
int slices_for(double radius_px, double tolerance_px, int max_slices) {
  static constexpr int kLevels[] = {8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256};
  const double need =
      radius_px <= tolerance_px ? 3.0 : M_PI / std::acos(1.0 - tolerance_px / radius_px);
  for (int n : kLevels)
    if (n >= need) return std::min(n, max_slices);
  return max_slices;
}

// The GL context of the calling thread, made on its first render and kept current in it until
// the thread ends. Binding a context to a buffer is what costs (llvmpipe sets its framebuffer
// up anew: 40 % of a 320 x 240 frame), so it happens only when a thread goes from one
// renderer's buffer to another's; and a context that lives and dies with its thread is never
// current anywhere else, so no thread can be left with a destroyed context current.
// Set by exit(): from then on a thread that ends leaves its context to the process's end. TBB's
// workers end during exit, after main() returned, and may run their thread-local destructors
// while (or after) Mesa tears itself down; OSMesaMakeCurrent then crashed (a segfault at the
// exit of one pretrain_bench run in five).
std::atomic<bool> g_exiting{false};

struct ThreadGl {
  OSMesaContext ctx = nullptr;
  const std::uint8_t* buffer = nullptr;  // what ctx is bound to
  int width = 0, height = 0;
  float ambient = -1;  // the lighting set up for it
  unsigned box = 0;    // the box's display list (0: GL state not set up yet)
  // display lists of spheres and cylinders by slices, compiled on first use
  std::map<int, unsigned> spheres, cylinders;
  // By image size: the boxes the last frame of that size was drawn in, nullopt after a whole
  // frame. OSMesa (Gallium) renders into a buffer of its own per format and size, shared by
  // every user buffer of that size, and copies it out at glFinish: what a boxed frame must
  // clear is what this context drew last at that size, whatever buffer that went to.
  std::map<std::pair<int, int>, std::optional<std::vector<PixelBox>>> boxed;
  ~ThreadGl() {
    if (!ctx || g_exiting.load()) return;
    OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(ctx);
  }
};

ThreadGl& thread_gl() {
  // registered after Mesa was loaded, so exit() runs it before Mesa's own teardown
  static const bool at_exit = [] { return std::atexit([] { g_exiting = true; }) == 0; }();
  (void)at_exit;
  thread_local ThreadGl t;
  if (!t.ctx) {
    t.ctx = OSMesaCreateContextExt(OSMESA_BGRA, 24, 0, 0, nullptr);
    if (!t.ctx) throw BackendError("OSMesa: cannot create an offscreen GL context");
  }
  return t;
}

}  // namespace

SceneRenderer::SceneRenderer(RenderOptions options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  configure_process();
  gl();         // fail early if OSMesa lacks an entry point
  thread_gl();  // ... or cannot make a context
}

SceneRenderer::~SceneRenderer() = default;

void SceneRenderer::render(const SimScene& scene, const CameraModel& camera, Image& out) {
  render(scene.shapes(), camera, scene.mount_pose(), out);
}

void SceneRenderer::render(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                           const Pose& mount_in_world, Image& out) {
  render_bgra(shapes, camera, mount_in_world, impl_->bgra);
  bgra_to_image(impl_->bgra, camera.width, camera.height, out);
}

void bgra_to_image(const std::vector<std::uint8_t>& bgra, int width, int height, Image& out) {
  out.width = width;
  out.height = height;
  out.bgr.resize(static_cast<std::size_t>(width) * height * 3);
  const cv::Mat src(height, width, CV_8UC4, const_cast<std::uint8_t*>(bgra.data()));
  cv::Mat dst(height, width, CV_8UC3, out.bgr.data());
  cv::cvtColor(src, dst, cv::COLOR_BGRA2BGR);
}

void SceneRenderer::render_bgra(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                                const Pose& mount_in_world, std::vector<std::uint8_t>& bgra) {
  draw(shapes, camera, mount_in_world, bgra, nullptr, nullptr);
}

void SceneRenderer::render_bgra(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                                const Pose& mount_in_world, BoxedFrame& frame,
                                const std::vector<PixelBox>& boxes) {
  const int w = camera.width, h = camera.height;
  // within the image, and the boxes that overlap merged into one (drawn once)
  std::vector<PixelBox> merged;
  for (const PixelBox& b : boxes) {
    const PixelBox c{std::clamp(b.x0, 0, w), std::clamp(b.y0, 0, h), std::clamp(b.x1, 0, w),
                     std::clamp(b.y1, 0, h)};
    if (c.x1 > c.x0 && c.y1 > c.y0) merged.push_back(c);
  }
  for (bool again = true; again;) {
    again = false;
    for (std::size_t i = 0; i < merged.size() && !again; ++i)
      for (std::size_t j = i + 1; j < merged.size() && !again; ++j) {
        PixelBox& a = merged[i];
        const PixelBox& b = merged[j];
        if (a.x0 >= b.x1 || b.x0 >= a.x1 || a.y0 >= b.y1 || b.y0 >= a.y1) continue;
        a = {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1),
             std::max(a.y1, b.y1)};
        merged.erase(merged.begin() + static_cast<std::ptrdiff_t>(j));
        again = true;
      }
  }
  const bool clean = frame.clean && frame.width == w && frame.height == h;
  frame.clean = false;  // until drawn
  draw(shapes, camera, mount_in_world, frame.bgra, &merged, clean ? &frame.drawn : nullptr);
  frame.drawn = std::move(merged);
  frame.width = w, frame.height = h;
  frame.clean = true;
}

void SceneRenderer::draw(const std::vector<VisualShape>& shapes, const CameraModel& camera,
                         const Pose& mount_in_world, std::vector<std::uint8_t>& bgra,
                         const std::vector<PixelBox>* boxes, const std::vector<PixelBox>* stale) {
  const Gl& g = gl();
  const int w = camera.width, h = camera.height;
  bgra.resize(static_cast<std::size_t>(w) * h * 4);
  ThreadGl& t = thread_gl();
  if (t.buffer != bgra.data() || t.width != w || t.height != h) {
    t.buffer = nullptr;
    if (!OSMesaMakeCurrent(t.ctx, bgra.data(), GL_UNSIGNED_BYTE, w, h))
      throw BackendError("OSMesa: cannot make the context current for a " + std::to_string(w) +
                         "x" + std::to_string(h) + " image");
    OSMesaPixelStore(OSMESA_Y_UP, 0);  // row 0 is the top row
    t.buffer = bgra.data(), t.width = w, t.height = h;
  }

  if (!t.box) {
    // Display lists are per context: compiled once, on first use, then replayed.
    t.box = compile(g, box_mesh());
    g.glEnable(GL_DEPTH_TEST);
    g.glDepthFunc(GL_LESS);
    g.glEnable(GL_CULL_FACE);
    g.glCullFace(GL_BACK);
    g.glFrontFace(GL_CCW);
    g.glEnable(GL_NORMALIZE);  // shapes are scaled non-uniformly
    g.glShadeModel(GL_SMOOTH);
    g.glEnable(GL_LIGHTING);
    g.glEnable(GL_LIGHT0);
    g.glEnable(GL_COLOR_MATERIAL);
    g.glColorMaterial(GL_FRONT, GL_AMBIENT_AND_DIFFUSE);
  }
  if (t.ambient != options_.ambient) {  // renderers of one thread may light differently
    t.ambient = options_.ambient;
    const float amb = options_.ambient, dif = 1.0f - options_.ambient;
    const float model_ambient[4] = {amb, amb, amb, 1};
    const float none[4] = {0, 0, 0, 1};
    const float diffuse[4] = {dif, dif, dif, 1};
    g.glLightModelfv(GL_LIGHT_MODEL_AMBIENT, model_ambient);
    g.glLightfv(GL_LIGHT0, GL_AMBIENT, none);
    g.glLightfv(GL_LIGHT0, GL_DIFFUSE, diffuse);
    g.glLightfv(GL_LIGHT0, GL_SPECULAR, none);
  }

  g.glViewport(0, 0, w, h);
  const auto& bg = options_.background;
  g.glClearColor(bg.x(), bg.y(), bg.z(), 1);
  // GL's window rows count from the bottom
  auto scissor = [&](const PixelBox& b) { g.glScissor(b.x0, h - b.y1, b.x1 - b.x0, b.y1 - b.y0); };
  // what the last frame of this size in this context drew, and what this buffer's last frame
  // drew (either may be what the pixels hold, depending on how OSMesa keeps its buffers)
  std::optional<std::vector<PixelBox>>& last = t.boxed[{w, h}];
  if (!stale || !last) {
    g.glDisable(GL_SCISSOR_TEST);
    g.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  } else {
    // all but those boxes is the background already: clear them, and the boxes to be drawn
    g.glEnable(GL_SCISSOR_TEST);
    for (const std::vector<PixelBox>* list :
         {static_cast<const std::vector<PixelBox>*>(&*last), stale, boxes})
      for (const PixelBox& b : *list) {
        scissor(b);
        g.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      }
    g.glDisable(GL_SCISSOR_TEST);
  }
  last = boxes ? std::optional<std::vector<PixelBox>>(*boxes) : std::nullopt;

  // Pinhole of CameraModel: principal point at the image centre, focal length f px.
  const double f = camera.focal_px(), n = options_.near_mm;
  g.glMatrixMode(GL_PROJECTION);
  g.glLoadIdentity();
  g.glFrustum(-0.5 * w * n / f, 0.5 * w * n / f, -0.5 * h * n / f, 0.5 * h * n / f, n,
              options_.far_mm);

  // GL's eye frame has y up and looks down -z; the camera frame has y down and looks down +z.
  Pose flip = Pose::Identity();
  flip.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Pose view = flip * (mount_in_world * camera.mount).inverse();
  g.glMatrixMode(GL_MODELVIEW);
  g.glLoadIdentity();
  const float light_at_eye[4] = {0, 0, 0, 1};
  g.glLightfv(GL_LIGHT0, GL_POSITION, light_at_eye);

  // The side planes of the part of the frustum that a box of pixels sees, in the eye frame
  // (through the eye; unit normals pointing out): column x is at eye x / -z = (x - w/2) / f,
  // row y at eye y / -z = (h/2 - y) / f. The whole image's box gives the frustum's own.
  auto sides_of = [&](const PixelBox& b) {
    const double right = (b.x1 - 0.5 * w) / f, left = (b.x0 - 0.5 * w) / f;
    const double top = (0.5 * h - b.y0) / f, bottom = (0.5 * h - b.y1) / f;
    return std::array<Vec3, 4>{Vec3(1, 0, right).normalized(), Vec3(-1, 0, -left).normalized(),
                               Vec3(0, 1, top).normalized(), Vec3(0, -1, -bottom).normalized()};
  };
  auto list_for = [&](std::map<int, unsigned>& lists, int slices, bool sphere) {
    unsigned& l = lists[slices];  // of this thread's context
    if (!l) l = compile(g, sphere ? sphere_mesh(slices) : cylinder_mesh(slices));
    return l;
  };
  auto draw_in = [&](const PixelBox& box) {
    const std::array<Vec3, 4> sides = sides_of(box);
    for (const VisualShape& s : shapes) {
      Eigen::Affine3d m = view * s.pose;
      const double round = round_radius(s), bound = bounding_radius(s);
      // wholly outside the view, or the box (behind the near plane, beyond the far one, beside
      // a side): not drawn, the same pixels for less
      const Vec3 c = m.translation();
      bool outside = c.z() - bound > -n || -c.z() - bound > options_.far_mm;
      for (const Vec3& side : sides) outside = outside || side.dot(c) > bound;
      if (outside) continue;
      // the tessellation follows the shape's size on screen, at its nearest
      const double depth = std::max(n, -c.z() - bound);
      // (the markers' outlines are what the detector measures; anything else only occludes)
      const bool marker = s.role == "tip_marker" || s.role == "target";
      const double tolerance =
          marker ? options_.tessellation_px : std::max(options_.tessellation_px, kOtherOutlinePx);
      const int slices = slices_for(f * round / depth, tolerance, options_.sphere_slices);
      unsigned list = t.box;
      switch (s.kind) {
        case VisualShape::Kind::Sphere:
          m.scale(Vec3::Constant(s.size.x()));
          list = list_for(t.spheres, slices, true);
          break;
        case VisualShape::Kind::Cylinder:
          m.scale(Vec3(s.size.x(), s.size.y(), s.size.z()));
          list = list_for(t.cylinders, slices, false);
          break;
        case VisualShape::Kind::Box:
          m.scale(s.size);
          break;
      }
      g.glLoadMatrixd(m.matrix().data());
      g.glColor3f(s.rgb.x(), s.rgb.y(), s.rgb.z());
      g.glCallList(list);
    }
  };
  if (!boxes) {
    draw_in({0, 0, w, h});
  } else {
    g.glEnable(GL_SCISSOR_TEST);
    for (const PixelBox& b : *boxes) {
      scissor(b);
      draw_in(b);
    }
    g.glDisable(GL_SCISSOR_TEST);
  }
  g.glFinish();  // the pixels land in the buffer here
  const unsigned err = g.glGetError();
  if (err != GL_NO_ERROR) throw BackendError("OSMesa: GL error " + std::to_string(err));
}

std::optional<PixelBox> SceneRenderer::screen_box(const VisualShape& s, const CameraModel& camera,
                                                  const Pose& mount_in_world) const {
  const int w = camera.width, h = camera.height;
  const PixelBox whole{0, 0, w, h};
  // the shape's bounding sphere in the camera frame (z forward, y down), as the culling uses
  const double r = bounding_radius(s);
  const Vec3 c = (mount_in_world * camera.mount).inverse() * s.pose.translation();
  if (c.z() + r <= options_.near_mm || c.z() - r > options_.far_mm) return std::nullopt;
  if (c.z() - r <= options_.near_mm) return whole;
  // over the cube around the sphere, x / z is largest at the cube's largest x and, where that
  // is positive, its smallest z (and so on): a box that holds the sphere's silhouette
  const double f = camera.focal_px(), zn = c.z() - r, zf = c.z() + r;
  auto lo = [&](double a) { return f * (a - r) / (a - r < 0 ? zn : zf); };
  auto hi = [&](double a) { return f * (a + r) / (a + r > 0 ? zn : zf); };
  PixelBox b;
  b.x0 = static_cast<int>(std::floor(lo(c.x()) + 0.5 * w)) - 2;
  b.x1 = static_cast<int>(std::ceil(hi(c.x()) + 0.5 * w)) + 2;
  b.y0 = static_cast<int>(std::floor(lo(c.y()) + 0.5 * h)) - 2;
  b.y1 = static_cast<int>(std::ceil(hi(c.y()) + 0.5 * h)) + 2;
  b.x0 = std::max(b.x0, 0), b.y0 = std::max(b.y0, 0);
  b.x1 = std::min(b.x1, w), b.y1 = std::min(b.y1, h);
  if (b.x1 <= b.x0 || b.y1 <= b.y0) return std::nullopt;
  return b;
}

std::vector<std::array<std::uint8_t, 3>> SceneRenderer::lit_bgr(const Eigen::Vector3f& rgb) const {
  std::vector<std::array<std::uint8_t, 3>> out;
  const double lo = std::clamp(static_cast<double>(options_.ambient), 0.0, 1.0);
  // steps finer than one 8-bit level of the brightest channel
  constexpr int kSteps = 512;
  for (int k = 0; k <= kSteps; ++k) {
    const double light = lo + (1.0 - lo) * k / kSteps;
    const int b = static_cast<int>(std::lround(255.0 * std::clamp(rgb.z() * light, 0.0, 1.0)));
    const int g = static_cast<int>(std::lround(255.0 * std::clamp(rgb.y() * light, 0.0, 1.0)));
    const int r = static_cast<int>(std::lround(255.0 * std::clamp(rgb.x() * light, 0.0, 1.0)));
    for (int db = -1; db <= 1; ++db)
      for (int dg = -1; dg <= 1; ++dg)
        for (int dr = -1; dr <= 1; ++dr)
          out.push_back({static_cast<std::uint8_t>(std::clamp(b + db, 0, 255)),
                         static_cast<std::uint8_t>(std::clamp(g + dg, 0, 255)),
                         static_cast<std::uint8_t>(std::clamp(r + dr, 0, 255))});
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace calfree::vision
