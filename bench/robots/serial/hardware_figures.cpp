// The hardware path's figures for the note (issue 7), medians over repeated runs:
//
//   1. round-trip time of one command over the pseudo-terminal: state() (get_position ->
//      position) and a 1 mm move_by (move_rel -> busy + done), the serial driver against the twin
//      serving the PA-10 (Bullet, kinematic);
//   2. observation latency: `captured` reading the twin's MJPEG streams (after a 20 mm move over
//      the serial line) against `rendered` in-process (after the same move in simulation), and
//      whether the captured frame shows the arm after the move (target pixel error against the
//      exact projection of the twin's scene: a frame from before the move is off by about 9 px),
//      after a 20 mm move and after a home that follows a ball move;
//   3. one reach episode (neighbour_spsa from an empty database, same seed) over the twin against
//      the same episode in simulation: moves, final J, tip error (ground truth of either scene),
//      wall time.
//
// The twin is hosted in this process (calfree::twin::HardwareTwin, what `calfree twin` runs), so
// its scene's ground truth can be read; the driver side loads the unchanged
// configs/hardware.yaml with the port and the stream URLs set, exactly as the CLI does.
//
//   build-hw/bin/hardware_figures [--episodes 5] [--observations 60] [--fps 25 --fps 100]
//                                 [--json FILE]
#include <calfree/engine/episode.hpp>
#include <calfree/engine/setup.hpp>
#include <calfree/serial/serial_robot.hpp>
#include <calfree/twin/hardware_twin.hpp>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace {

using namespace calfree;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}
double median(const std::vector<double>& v) { return quantile(v, 0.5); }

const std::vector<std::string> kSimSets = {"robot.plugin=bullet_pa10", "robot.dynamics=kinematic",
                                           "vision.plugin=rendered"};

// The twin of one frame rate, with the driver side (hardware.yaml) connected to it.
struct Bench {
  std::shared_ptr<const engine::Setup> sim;
  std::unique_ptr<Robot> robot;
  std::unique_ptr<Vision> vision;
  std::unique_ptr<twin::HardwareTwin> hw;
  std::shared_ptr<const engine::Setup> hardware;
  engine::Session session;

  Bench(const std::string& configs, const std::string& link, double fps, bool sync) {
    sim = engine::Setup::load(configs + "/sim.yaml", kSimSets);
    robot = sim->make_robot();
    vision = sim->plugins().make_vision(sim->plugin("vision"), sim->params("vision"),
                                        VisionContext{sim->rig(), *robot});
    twin::TwinOptions o;
    o.serial_link = link;
    o.mjpeg.fps = fps;
    o.camera_sync = sync;
    o.device.name = "calfree twin (figures)";
    hw = std::make_unique<twin::HardwareTwin>(*robot, vision.get(), o);
    hw->start();
    const auto* s = hw->server();
    hardware = engine::Setup::load(configs + "/hardware.yaml",
                                   {"robot.port=" + link, "vision.sources=[" + s->stream_url(0) +
                                                              "," + s->stream_url(1) + "]"});
    session = hardware->make_session();
  }
  // The exact target pixel of camera `c` in the twin's scene now.
  std::array<std::optional<Vec2>, 2> true_target_px() {
    std::lock_guard lock(hw->robot_mutex());
    const Pose mount = hw->scene().mount_pose();
    const Vec3 t = hw->scene().target();
    return {sim->rig().cameras[0].project(mount, t), sim->rig().cameras[1].project(mount, t)};
  }
  double true_tip_error_mm() {
    std::lock_guard lock(hw->robot_mutex());
    return (hw->scene().tip_marker() - hw->scene().target()).norm();
  }
};

// The link alone: the serial driver against a twin without cameras (no camera sync).
nlohmann::json rtt(const std::string& configs, const std::string& link, int n) {
  const auto sim = engine::Setup::load(configs + "/sim.yaml", kSimSets);
  auto robot = sim->make_robot();
  twin::TwinOptions o;
  o.serial_link = link;
  o.http = false;
  twin::HardwareTwin hw(*robot, nullptr, o);
  hw.start();
  serial::SerialRobot::Options so;
  so.port = link;
  serial::SerialRobot r(so);
  r.home();
  std::vector<double> state_ms, move_ms;
  for (int i = 0; i < n; ++i) {
    auto t = Clock::now();
    r.state();
    state_ms.push_back(ms_since(t));
  }
  for (int i = 0; i < n; ++i) {
    auto t = Clock::now();
    r.move_by(Vec3(0, i % 2 ? -1.0 : 1.0, 0));
    move_ms.push_back(ms_since(t));
  }
  return {{"state_ms", median(state_ms)},
          {"state_p90_ms", quantile(state_ms, 0.9)},
          {"move_1mm_ms", median(move_ms)},
          {"move_1mm_p90_ms", quantile(move_ms, 0.9)},
          {"retransmits", r.link_stats().retransmits},
          {"n", n}};
}

// Observation after a 20 mm move, alternating in y; ball 300 mm ahead of the home tip.
nlohmann::json captured_latency(Bench& b, int n) {
  Robot& r = *b.session.robot;
  r.home();
  b.hw->set_target(Vec3(750, 0, 600));
  b.session.vision->observe();  // first frames (stream start-up) are not part of the figure
  std::vector<double> obs_ms, err_px;
  int stale = 0, lost = 0;
  for (int i = 0; i < n; ++i) {
    r.move_by(Vec3(0, i % 2 ? -20.0 : 20.0, 0));
    const auto t = Clock::now();
    const Observation o = b.session.vision->observe();
    obs_ms.push_back(ms_since(t));
    const auto truth = b.true_target_px();
    double worst = 0;
    for (int c = 0; c < 2; ++c) {
      if (!o.cameras[c].target.visible || !truth[c]) {
        ++lost;
        continue;
      }
      worst = std::max(worst, (o.cameras[c].target.px - *truth[c]).norm());
    }
    err_px.push_back(worst);
    if (worst > 5) ++stale;
  }
  // after the ball moves and the arm homes (what every pretraining episode on the twin starts
  // with): the first observation must show the new ball
  int stale_home = 0;
  for (int i = 0; i < n; ++i) {
    b.hw->set_target(Vec3(750, i % 2 ? -100.0 : 100.0, 600));
    r.home();
    const Observation o = b.session.vision->observe();
    const auto truth = b.true_target_px();
    double worst = 0;
    for (int c = 0; c < 2; ++c)
      if (o.cameras[c].target.visible && truth[c])
        worst = std::max(worst, (o.cameras[c].target.px - *truth[c]).norm());
    if (worst > 5) ++stale_home;
  }
  return {{"observe_ms", median(obs_ms)},
          {"observe_p90_ms", quantile(obs_ms, 0.9)},
          {"stale_after_home", stale_home},
          {"target_error_px", median(err_px)},
          {"target_error_max_px", quantile(err_px, 1.0)},
          {"stale_frames", stale},
          {"lost_sightings", lost},
          {"n", n}};
}

nlohmann::json rendered_latency(const std::string& configs, int n) {
  const auto sim = engine::Setup::load(configs + "/sim.yaml", kSimSets);
  engine::Session s = sim->make_session();
  s.robot->home();
  s.robot->scene()->set_target(Vec3(750, 0, 600));
  s.vision->observe();
  std::vector<double> obs_ms;
  for (int i = 0; i < n; ++i) {
    s.robot->move_by(Vec3(0, i % 2 ? -20.0 : 20.0, 0));
    const auto t = Clock::now();
    s.vision->observe();
    obs_ms.push_back(ms_since(t));
  }
  return {{"observe_ms", median(obs_ms)}, {"observe_p90_ms", quantile(obs_ms, 0.9)}, {"n", n}};
}

struct EpisodeFigure {
  int moves = 0;
  double final_J = NAN, tip_error_mm = NAN, wall_s = 0;
  bool success = false;
};

EpisodeFigure episode(const engine::Setup& setup, engine::Session& s,
                      const std::optional<Vec3>& target) {
  Database db(setup.rig().grid);  // empty: the learner's cold path, SPSA from scratch
  Rng rng(episode_seed(1, 0));
  const auto t = Clock::now();
  const engine::EpisodeRun run =
      engine::run_episode(setup, s, db, rng, engine::fixed_target(target));
  EpisodeFigure f;
  f.wall_s = ms_since(t) / 1000;
  f.moves = run.result.moves;
  f.final_J = run.result.final_J;
  f.tip_error_mm = run.result.tip_error_mm;
  f.success = run.result.success;
  return f;
}

nlohmann::json to_json(const EpisodeFigure& f) {
  return {{"moves", f.moves},
          {"final_J", f.final_J},
          {"tip_error_mm", f.tip_error_mm},
          {"wall_s", f.wall_s},
          {"success", f.success}};
}

nlohmann::json episodes(Bench& b, const std::string& configs, int k) {
  const auto sim = engine::Setup::load(configs + "/sim.yaml", kSimSets);
  engine::Session s = sim->make_session();
  nlohmann::json rows = nlohmann::json::array();
  std::vector<double> moves[2], J[2], err[2], wall[2];
  int ok[2] = {0, 0};
  for (int i = 0; i < k; ++i) {
    s.robot->home();
    Rng trng(episode_seed(11, static_cast<std::uint64_t>(i)));
    const Vec3 target = engine::sample_target(*sim, *s.robot, trng);
    const EpisodeFigure in_sim = episode(*sim, s, target);
    b.hw->set_target(target);
    EpisodeFigure over = episode(*b.hardware, b.session, std::nullopt);
    over.tip_error_mm = b.true_tip_error_mm();
    const EpisodeFigure* both[2] = {&in_sim, &over};
    for (int w = 0; w < 2; ++w) {
      moves[w].push_back(both[w]->moves);
      J[w].push_back(both[w]->final_J);
      err[w].push_back(both[w]->tip_error_mm);
      wall[w].push_back(both[w]->wall_s);
      ok[w] += both[w]->success;
    }
    rows.push_back({{"target_mm", {target.x(), target.y(), target.z()}},
                    {"simulation", to_json(in_sim)},
                    {"twin", to_json(over)}});
    std::fprintf(
        stderr, "episode %d: simulation %d moves J %.1f %.2f s | twin %d moves J %.1f %.2f s\n", i,
        in_sim.moves, in_sim.final_J, in_sim.wall_s, over.moves, over.final_J, over.wall_s);
  }
  auto summary = [&](int w) {
    return nlohmann::json{{"moves", median(moves[w])},
                          {"final_J", median(J[w])},
                          {"tip_error_mm", median(err[w])},
                          {"wall_s", median(wall[w])},
                          {"success", ok[w]}};
  };
  return {{"episodes", rows}, {"simulation", summary(0)}, {"twin", summary(1)}, {"n", k}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "calfree hardware figures: serial round trip, MJPEG observation latency, reach "
      "over the twin vs in simulation"};
  int k = 5, n = 60, n_rtt = 300;
  std::vector<double> fps = {25, 100};
  std::string json_path, configs = CALFREE_CONFIGS;
  bool no_sync = false;
  app.add_option("--episodes", k, "reach episodes (targets)")->capture_default_str();
  app.add_option("--observations", n, "observations per latency figure")->capture_default_str();
  app.add_option("--round-trips", n_rtt, "commands per round-trip figure")->capture_default_str();
  app.add_option("--fps", fps, "twin camera frame rates to measure at")->capture_default_str();
  app.add_option("--configs", configs, "folder of sim.yaml and hardware.yaml")
      ->capture_default_str();
  app.add_option("--json", json_path, "write every figure as JSON");
  app.add_flag("--no-camera-sync", no_sync,
               "the twin replies to moves at once (calfree twin "
               "--no-camera-sync): frames in flight may predate the move");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  const auto dir =
      std::filesystem::temp_directory_path() / ("calfree-figures-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string link = (dir / "arm").string();

  nlohmann::json out;
  out["round_trip"] = rtt(configs, link, n_rtt);
  out["rendered_in_process"] = rendered_latency(configs, n);
  for (double f : fps) {
    Bench b(configs, link, f, !no_sync);
    nlohmann::json r;
    r["fps"] = f;
    r["camera_sync"] = !no_sync;
    r["captured_over_mjpeg"] = captured_latency(b, n);
    r["reach"] = episodes(b, configs, k);
    out["twin"].push_back(r);
  }
  std::filesystem::remove_all(dir);

  const auto& rt = out["round_trip"];
  std::printf(
      "round trip over the pty (PA-10 twin, no cameras): state %.3f ms (p90 %.3f), 1 mm move %.3f "
      "ms (p90 %.3f), over %d\n",
      rt["state_ms"].get<double>(), rt["state_p90_ms"].get<double>(),
      rt["move_1mm_ms"].get<double>(), rt["move_1mm_p90_ms"].get<double>(), n_rtt);
  const auto& rend = out["rendered_in_process"];
  std::printf("observation, rendered in-process: median %.2f ms (p90 %.2f) over %d\n",
              rend["observe_ms"].get<double>(), rend["observe_p90_ms"].get<double>(), n);
  for (const auto& r : out["twin"]) {
    const auto& c = r["captured_over_mjpeg"];
    std::printf("\ntwin at %.0f fps, camera sync %s\n", r["fps"].get<double>(),
                no_sync ? "off" : "on");
    std::printf(
        "  observation, captured over MJPEG: median %.2f ms (p90 %.2f); target error %.2f px "
        "(max %.2f); stale frames %d of %d after a move, %d of %d after a home\n",
        c["observe_ms"].get<double>(), c["observe_p90_ms"].get<double>(),
        c["target_error_px"].get<double>(), c["target_error_max_px"].get<double>(),
        c["stale_frames"].get<int>(), n, c["stale_after_home"].get<int>(), n);
    for (const char* w : {"simulation", "twin"}) {
      const auto& e = r["reach"][w];
      std::printf(
          "  reach (%d targets, cold) %-10s: moves %.0f, final J %.1f px, tip error %.1f mm, "
          "wall %.2f s, reached %d/%d\n",
          k, w, e["moves"].get<double>(), e["final_J"].get<double>(),
          e["tip_error_mm"].get<double>(), e["wall_s"].get<double>(), e["success"].get<int>(), k);
    }
  }
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  return 0;
}
