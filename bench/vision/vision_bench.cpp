// Vision benchmarks: observe() of each backend (rendered, projected, captured replaying a
// recording), the detector alone, and rendering alone with 1 and 2 threads. Run:
//   build/bin/vision_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// and read the _median rows. OpenCV is held to one thread (cv::setNumThreads(1)), as inside the
// engine's TBB workers; OSMesa rasterises in the calling thread (LP_NUM_THREADS=0, the
// renderer's default unless the variable is set).
#include <benchmark/benchmark.h>
#include <calfree/robot.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision/detector.hpp>
#include <calfree/vision/geometry.hpp>
#include <calfree/vision/recorder.hpp>
#include <calfree/vision/renderer.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <array>
#include <cstdio>
#include <map>

#include <unistd.h>
#include <filesystem>

#include "bullet_pa10.hpp"
#include "captured_vision.hpp"
#include "projected_vision.hpp"
#include "rendered_vision.hpp"

namespace calfree {
namespace {

// The PA-10-like tool (plate, rod, white marker) and the red ball, as in the tests.
class BenchRobot : public Robot, public SimScene {
 public:
  RobotState do_state() override { return {}; }
  void do_advance(double) override {}
  MoveResult do_home() override { return {}; }
  void do_stop() override {}
  SimScene* scene() override { return this; }
  std::vector<VisualShape> shapes() const override {
    std::vector<VisualShape> out(4);
    out[0].kind = VisualShape::Kind::Box;
    out[0].size = Vec3(10, 60, 60);
    out[0].pose = Pose(Eigen::Translation3d(tip_ - Vec3(110, 0, 0)));
    out[0].rgb = {0.35f, 0.35f, 0.4f};
    out[1].kind = VisualShape::Kind::Cylinder;
    out[1].size = Vec3(6, 6, 100);
    out[1].pose = Pose(Eigen::Translation3d(tip_ - Vec3(55, 0, 0)) *
                       Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
    out[1].rgb = {0.3f, 0.3f, 0.3f};
    out[2].kind = VisualShape::Kind::Sphere;
    out[2].size = Vec3::Constant(10);
    out[2].pose = Pose(Eigen::Translation3d(tip_));
    out[2].rgb = {1, 1, 1};
    out[2].role = "tip_marker";
    out[3].kind = VisualShape::Kind::Sphere;
    out[3].size = Vec3::Constant(20);
    out[3].pose = Pose(Eigen::Translation3d(target_));
    out[3].rgb = {0.9f, 0.05f, 0.05f};
    out[3].role = "target";
    return out;
  }
  Pose mount_pose() const override { return Pose(Eigen::Translation3d(tip_)); }
  Vec3 tip_marker() const override { return tip_; }
  Vec3 target() const override { return target_; }
  double target_radius_mm() const override { return 20; }
  void set_target(const Vec3& p) override { target_ = p; }

 protected:
  MoveResult do_move_by(const Vec3&) override { return {}; }
  void do_set_goal(const Vec3&) override {}

 private:
  Vec3 tip_{450, 0, 600}, target_{700, 60, 650};
};

CameraRig rig() {
  CameraRig r;  // 320 x 240, 60 deg
  r.cameras[0].mount = vision::look_at({-200, 100, 80}, {200, 0, 0});
  r.cameras[1].mount = vision::look_at({-200, -100, 80}, {200, 0, 0});
  return r;
}

Params defaults(const Schema& schema, const std::string& section = "vision") {
  Params p(section);
  for (const ParamSpec& s : schema)
    if (s.fallback) p.set(s.key, {*s.fallback, "default", ""});
  return p;
}

void BM_RenderedObserve(benchmark::State& state) {
  cv::setNumThreads(1);
  BenchRobot robot;
  const CameraRig r = rig();
  RenderedVision dut(defaults(calfree::schema_of<RenderedVision::Parameters>()), {r, robot});
  for (auto _ : state) benchmark::DoNotOptimize(dut.observe());
}
BENCHMARK(BM_RenderedObserve)->Unit(benchmark::kMillisecond);

void BM_ProjectedObserve(benchmark::State& state) {
  BenchRobot robot;
  const CameraRig r = rig();
  ProjectedVision dut(defaults(calfree::schema_of<ProjectedVision::Parameters>()), {r, robot});
  for (auto _ : state) benchmark::DoNotOptimize(dut.observe());
}
BENCHMARK(BM_ProjectedObserve)->Unit(benchmark::kMicrosecond);

// captured, replaying a recording of the rendered cameras (decode + the same detector, no
// drain): arg 0 = PNG sequences, 1 = Motion-JPEG videos, as the Recorder writes them. The
// recording has kFrames frames; the replay is reopened (untimed) before it runs out.
void BM_CapturedObserve(benchmark::State& state) {
  constexpr int kFrames = 40;
  cv::setNumThreads(1);
  BenchRobot robot;
  const CameraRig r = rig();
  const auto dir = std::filesystem::temp_directory_path() /
                   ("calfree-vision-bench-" + std::to_string(::getpid()));
  const auto format = state.range(0) ? vision::RecordFormat::Video : vision::RecordFormat::Png;
  std::vector<std::string> sources;
  {
    RenderedVision cams(defaults(calfree::schema_of<RenderedVision::Parameters>()), {r, robot});
    vision::Recorder rec(dir, format, 25);
    for (int i = 0; i < kFrames; ++i) {
      robot.set_target(Vec3(700, 60 - 3.0 * i, 650));  // the ball moves: frames differ
      cams.observe();
      rec.write(cams);
    }
    sources = {rec.source(0), rec.source(1)};
  }
  Params p = defaults(calfree::schema_of<CapturedVision::Parameters>());
  p.set("sources", {sources, "bench", ""});
  p.set("drain", {std::string("never"), "bench", ""});
  auto dut = std::make_unique<CapturedVision>(p, VisionContext{r, robot});
  int left = kFrames;
  for (auto _ : state) {
    if (left == 0) {
      state.PauseTiming();
      dut.reset();
      dut = std::make_unique<CapturedVision>(p, VisionContext{r, robot});
      left = kFrames;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(dut->observe());
    --left;
  }
  dut.reset();
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_CapturedObserve)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Camera A's rendered image of the bench scene, with OpenCV held to one thread: what the
// detector benchmarks and their floors work on.
Image camera_a_image() {
  cv::setNumThreads(1);
  BenchRobot robot;
  vision::SceneRenderer renderer;
  Image img;
  renderer.render(robot, rig().cameras[0], img);
  return img;
}

// The detector alone, per 320 x 240 image (both markers); arg 0 = sphere fit, 1 = centroid.
void BM_Detector(benchmark::State& state) {
  const CameraRig r = rig();
  const Image img = camera_a_image();
  vision::DetectorConfig c;
  if (state.range(0) == 1) c.centre = vision::DetectorConfig::Centre::Centroid;
  vision::MarkerDetector dut(c);
  if (state.range(0) == 2) {  // sphere fit on the frame as GL draws it (rendered observe())
    cv::Mat bgra;
    cv::cvtColor(vision::as_mat(img), bgra, cv::COLOR_BGR2BGRA);
    for (auto _ : state) benchmark::DoNotOptimize(dut.detect(bgra, &r.cameras[0]));
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(dut.detect(img, &r.cameras[0]));
}
// 0: sphere fit, 1: centroid, 2: sphere fit on a B G R A frame
BENCHMARK(BM_Detector)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// The detection floor: what any colour detector pays on a whole 320 x 240 image with OpenCV's
// vectorised primitives: HSV conversion, one colour threshold and the mask's moments.
void BM_DetectionFloor(benchmark::State& state) {
  const Image img = camera_a_image();
  const cv::Mat bgr = vision::as_mat(img);
  cv::Mat hsv, mask;
  for (auto _ : state) {
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(0, 128, 51), cv::Scalar(10, 255, 255), mask);
    benchmark::DoNotOptimize(cv::moments(mask, true));
  }
}
BENCHMARK(BM_DetectionFloor)->Unit(benchmark::kMicrosecond);

// The threshold floor: the cheapest colour threshold there is, a box in BGR (no conversion),
// and the mask's moments, over a whole 320 x 240 image.
void BM_ThresholdFloor(benchmark::State& state) {
  const Image img = camera_a_image();
  const cv::Mat bgr = vision::as_mat(img);
  cv::Mat mask;
  for (auto _ : state) {
    cv::inRange(bgr, cv::Scalar(0, 0, 128), cv::Scalar(80, 80, 255), mask);
    benchmark::DoNotOptimize(cv::moments(mask, true));
  }
}
BENCHMARK(BM_ThresholdFloor)->Unit(benchmark::kMicrosecond);

// Rendering alone: one 320 x 240 frame per iteration, each thread with its own renderer (GL
// context). items_per_second is frames per second over all threads.
void BM_RenderFrames(benchmark::State& state) {
  BenchRobot robot;
  const CameraRig r = rig();
  vision::SceneRenderer renderer;
  Image img;
  for (auto _ : state) renderer.render(robot, r.cameras[0], img);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderFrames)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMillisecond);

// Rendering the two frames of one observation alone, as RenderedVision::observe() does (the
// scene's shapes and mount pose read once): observe()'s floor.
void BM_RenderTwoFrames(benchmark::State& state) {
  BenchRobot robot;
  const CameraRig r = rig();
  vision::SceneRenderer renderer;
  std::array<Image, 2> img;
  for (auto _ : state) {
    const std::vector<VisualShape> shapes = robot.shapes();
    const Pose mount = robot.mount_pose();
    for (int c = 0; c < 2; ++c) renderer.render(shapes, r.cameras[c], mount, img[c]);
  }
}
BENCHMARK(BM_RenderTwoFrames)->Unit(benchmark::kMillisecond);

// the same two frames as GL draws them (B G R A), with no conversion to B G R: what rendered
// observe() renders before it detects, one buffer per camera
void render_two_frames_bgra(benchmark::State& state, const SimScene& scene, const CameraRig& r) {
  vision::SceneRenderer renderer;
  std::array<std::vector<std::uint8_t>, 2> frame;
  for (auto _ : state) {
    const std::vector<VisualShape> shapes = scene.shapes();
    const Pose mount = scene.mount_pose();
    for (int c = 0; c < 2; ++c) renderer.render_bgra(shapes, r.cameras[c], mount, frame[c]);
  }
}
void BM_RenderTwoFramesBgra(benchmark::State& state) {
  BenchRobot robot;
  render_two_frames_bgra(state, robot, rig());
}
BENCHMARK(BM_RenderTwoFramesBgra)->Unit(benchmark::kMillisecond);

// The simulated PA-10's own scene, what pretraining renders (bullet_pa10 at home: arm, tool,
// table, floor, and the ball in the middle of the target box), through the default rig's
// cameras; the bench scene above has the tool and the ball alone. Arg 0: whole frames, arg 1:
// render.markers_only (the boxes around the shapes that can look like a marker).
CameraRig default_rig() {
  CameraRig r;  // configs/sim.yaml: 320 x 240, 60 deg
  r.cameras[0].mount = vision::look_at({-150, 100, 80}, {300, 0, 0});
  r.cameras[1].mount = vision::look_at({-150, -100, 80}, {300, 0, 0});
  return r;
}

void BM_RenderPa10TwoFrames(benchmark::State& state) {
  bullet_pa10::BulletPa10 robot(
      defaults(calfree::schema_of<bullet_pa10::BulletPa10::Parameters>(), "robot"));
  robot.set_target(Vec3(750, 0, 600));
  render_two_frames_bgra(state, robot, default_rig());
}
BENCHMARK(BM_RenderPa10TwoFrames)->Unit(benchmark::kMillisecond);

void BM_RenderedObservePa10(benchmark::State& state) {
  cv::setNumThreads(1);
  bullet_pa10::BulletPa10 robot(
      defaults(calfree::schema_of<bullet_pa10::BulletPa10::Parameters>(), "robot"));
  robot.set_target(Vec3(750, 0, 600));
  const CameraRig r = default_rig();
  Params p = defaults(calfree::schema_of<RenderedVision::Parameters>());
  p.set("render.markers_only", {state.range(0) == 1, "bench", ""});
  RenderedVision dut(p, {r, robot});
  for (auto _ : state) benchmark::DoNotOptimize(dut.observe());
}
BENCHMARK(BM_RenderedObservePa10)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Prints the table as usual and then each figure against its floor, from the medians when the
// run has repetitions (else the single runs): detection against the detection floor, rendered
// observe() against rendering its two frames.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name != "median") continue;
      std::string name = run.benchmark_name();
      if (const auto cut = name.rfind("_median"); cut != std::string::npos) name.resize(cut);
      const double to_us = run.time_unit == benchmark::kNanosecond    ? 1e-3
                           : run.time_unit == benchmark::kMicrosecond ? 1.0
                           : run.time_unit == benchmark::kMillisecond ? 1e3
                                                                      : 1e6;
      (run.run_type == Run::RT_Aggregate ? median_ : single_)[name] =
          run.GetAdjustedCPUTime() * to_us;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    const auto& t = median_.empty() ? single_ : median_;
    auto ratio = [&](const char* what, const std::string& a, const std::string& b) {
      if (!t.count(a) || !t.count(b)) return;
      std::printf("%-52s %8.1f us / %8.1f us = %.2fx\n", what, t.at(a), t.at(b), t.at(a) / t.at(b));
    };
    std::printf("\nagainst the floors (%s, CPU time):\n",
                median_.empty() ? "single runs" : "medians");
    ratio("detector (sphere fit) / HSV threshold floor", "BM_Detector/0", "BM_DetectionFloor");
    ratio("detector (sphere fit) / BGR threshold floor", "BM_Detector/0", "BM_ThresholdFloor");
    ratio("rendered observe() / rendering the two frames", "BM_RenderedObserve",
          "BM_RenderTwoFrames");
    ratio("rendered observe() / the two frames, BGRA as drawn", "BM_RenderedObserve",
          "BM_RenderTwoFramesBgra");
    ratio("PA-10 scene: observe() / rendering the two frames", "BM_RenderedObservePa10/0",
          "BM_RenderPa10TwoFrames");
    ratio("PA-10 scene: observe(), markers_only / the two frames", "BM_RenderedObservePa10/1",
          "BM_RenderPa10TwoFrames");
  }

 private:
  std::map<std::string, double> median_, single_;
};

}  // namespace
}  // namespace calfree

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  calfree::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
