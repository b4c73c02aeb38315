// calfree twin: the hardware stand-in. Serves the simulated robot of a config as a serial
// device on a pseudo-terminal (docs/serial-protocol.md) and its two hand-eye cameras as MJPEG
// streams over HTTP, so configs/hardware.yaml (robot: serial, vision: captured) runs end to end
// with no arm at hand:
//
//   calfree twin --config configs/sim.yaml --serial-link /tmp/calfree-arm --http 127.0.0.1:8090
//   calfree reach --config configs/hardware.yaml --set robot.port=/tmp/calfree-arm
//
// --target-on-home re-places the ball at a new seeded random position, in view of both cameras
// from home, every time the device executes a home command: on hardware, pretraining leaves the
// target to the world, and this is the twin's world (one target per episode, as the paper's
// Fig. 7 establishes the database). Fault injection flags (--drop-every, --corrupt-every, ...)
// make the device misbehave for tests; --baud, --serial-latency, --move-speed,
// --camera-latency and --camera-jitter make it as slow as a real arm on a real line. A move's
// reply waits for a camera frame of the arm after the move (--no-camera-sync: at once), so an
// observation after the reply is never stale. --ball-path moves the ball along the config's
// track path; GET /truth (loopback only) says where the tip and the ball really are. Runs
// until SIGINT/SIGTERM or --duration; removes the symlink on the way out.
#include "commands.hpp"

#include <calfree/engine/episode.hpp>
#include <calfree/engine/trajectory.hpp>
#include <calfree/scene.hpp>
#include <calfree/twin/hardware_twin.hpp>

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

namespace calfree::cli {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

// "HOST:PORT" -> host, port
std::pair<std::string, int> parse_http(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw UsageError("--http: expected HOST:PORT, e.g. 127.0.0.1:8090, got '" + text + "'");
  int port = -1;
  try {
    std::size_t used = 0;
    port = std::stoi(text.substr(colon + 1), &used);
    if (used != text.size() - colon - 1) port = -1;
  } catch (const std::exception&) {
  }
  if (port < 0 || port > 65535)
    throw UsageError("--http: port must be 0..65535, got '" + text.substr(colon + 1) + "'");
  return {text.substr(0, colon), port};
}

}  // namespace

void add_twin_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    std::string serial_link;
    std::string http = "127.0.0.1:8090";
    bool no_http = false;
    bool no_camera_sync = false;
    double fps = 25;
    double camera_latency_s = 0, camera_jitter_s = 0;
    bool ball_path = false;
    std::string target;
    bool target_on_home = false;
    std::uint64_t target_seed = 1;
    double duration_s = 0;
    bool json = false;
    twin::DeviceFaults faults;
    int baud = 0;
    double latency_s = 0;
    double move_speed_mm_s = 0;
  };
  auto opts = std::make_shared<Options>();
  auto* cmd =
      app.add_subcommand("twin",
                         "Stand in for the hardware: the simulated robot as a serial device on a "
                         "pseudo-terminal, its cameras as MJPEG streams over HTTP");
  add_config_options(*cmd, opts->config);
  cmd->add_option("--serial-link", opts->serial_link,
                  "path of the symlink to the pseudo-terminal (the driver's robot.port)")
      ->required();
  cmd->add_option(
         "--http", opts->http,
         "HOST:PORT of the camera server (port 0: any free port, printed); loopback unless "
         "told otherwise")
      ->capture_default_str();
  cmd->add_flag("--no-http", opts->no_http, "serve no cameras (serial device only)");
  cmd->add_flag("--no-camera-sync", opts->no_camera_sync,
                "reply to a move at once; by default a move's reply waits until both cameras have "
                "published a frame rendered after it (up to 2 frames), as a real arm reports done "
                "once settled, so no observation after the reply shows the arm before the move");
  cmd->add_option("--fps", opts->fps, "camera frames per second")
      ->check(CLI::Range(0.1, 200.0))
      ->capture_default_str();
  cmd->add_option("--camera-latency", opts->camera_latency_s,
                  "seconds from taking a camera image to serving it (a network camera's exposure, "
                  "encoding and transport)")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str()
      ->group("Hardware timing");
  cmd->add_option("--camera-jitter", opts->camera_jitter_s,
                  "up to this many seconds more, uniformly drawn per frame (frames keep their "
                  "order)")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str()
      ->group("Hardware timing");
  cmd->add_flag("--ball-path", opts->ball_path,
                "move the ball along the config's track path (track.trajectory, speed_mm_s, "
                "center_mm, ...) in the twin's robot time, as `calfree track` moves it in "
                "simulation; GET /truth tells where it is");
  cmd->add_option("--target", opts->target,
                  "place the target ball at X,Y,Z mm (default: where the config puts it); "
                  "POST /target?x=&y=&z= moves it later");
  cmd->add_flag("--target-on-home", opts->target_on_home,
                "every home command re-places the ball at a random position (seeded, drawn "
                "from the config's targets box, --set targets.min_mm=... / max_mm=...) that both "
                "cameras see from home: varied targets for `calfree pretrain` on the twin");
  cmd->add_option("--target-seed", opts->target_seed,
                  "seed of --target-on-home: the Nth home draws from episode_seed(seed, N)")
      ->capture_default_str();
  cmd->add_option("--duration", opts->duration_s,
                  "stop after this many seconds (0: run until "
                  "Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag(
      "--json", opts->json,
      "print {serial_link, device, cameras, truth, target_mm, target_on_home} as JSON once ready");
  // hardware timing: a faithful stand-in for a real arm on a real line, not a fault
  cmd->add_option("--baud", opts->baud,
                  "write replies no faster than BAUD / 10 bytes per second (0: unthrottled)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group("Hardware timing");
  cmd->add_option("--serial-latency", opts->latency_s,
                  "send each serial reply this many seconds after it is ready")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group("Hardware timing");
  cmd->add_option("--move-speed", opts->move_speed_mm_s,
                  "mm/s: hold a move's done (in progress meanwhile) until the tip could have "
                  "travelled it at this speed (0: as soon as the simulation has executed it)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->group("Hardware timing");

  auto& f = opts->faults;
  cmd->add_option("--drop-every", f.drop_every, "fault: drop every Nth reply")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--corrupt-every", f.corrupt_every, "fault: corrupt every Nth reply")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--garbage-every", f.garbage_every, "fault: noise before every Nth reply")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--delay", f.delay_s, "fault: hold every reply this many seconds")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--stall-after", f.stall_after, "fault: stop answering after N moves")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--disconnect-after", f.disconnect_after, "fault: hang up during move N+1")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");
  cmd->add_option("--fault-after", f.fault_after, "fault: report a drive fault from move N+1 on")
      ->check(CLI::NonNegativeNumber)
      ->group("Fault injection");

  cmd->callback([&runner, opts] {
    runner = [opts] {
      std::optional<Vec3> target;
      if (!opts->target.empty()) target = parse_vec3(opts->target, "--target");
      std::pair<std::string, int> http;
      if (!opts->no_http) http = parse_http(opts->http);

      auto setup = load_setup(opts->config);
      std::unique_ptr<Robot> robot = setup->make_robot();
      SimScene* scene = robot->scene();
      if (!scene)
        throw UsageError("twin: robot plugin '" + setup->plugin("robot").name +
                         "' has no simulated scene; give a simulation config (configs/sim.yaml)");
      if (target && opts->target_on_home)
        throw UsageError("twin: --target and --target-on-home exclude each other");
      if (opts->ball_path && (target || opts->target_on_home))
        throw UsageError(
            "twin: --ball-path moves the ball itself; drop --target / --target-on-home");
      if (target) scene->set_target(*target);
      std::unique_ptr<Vision> vision;
      if (!opts->no_http) {
        vision = setup->plugins().make_vision(setup->plugin("vision"), setup->params("vision"),
                                              VisionContext{setup->rig(), *robot});
        vision->observe();
        std::array<Image, 2> probe;
        if (!vision->last_images(probe))
          throw UsageError("twin: vision plugin '" + setup->plugin("vision").name +
                           "' renders no images; use --set vision.plugin=rendered, or --no-http");
      }

      twin::TwinOptions to;
      to.serial_link = opts->serial_link;
      to.http = !opts->no_http;
      to.mjpeg.host = http.first;
      to.mjpeg.port = http.second;
      to.mjpeg.fps = opts->fps;
      to.mjpeg.latency_s = opts->camera_latency_s;
      to.mjpeg.jitter_s = opts->camera_jitter_s;
      std::optional<engine::Trajectory> path;
      if (opts->ball_path) {
        path.emplace(setup->section<engine::TrackSection>().path);
        to.ball_path = [&path](double t, double dt) { return path->at(t, dt); };
      }
      to.camera_sync = !opts->no_camera_sync;
      twin::DeviceOptions& dopt = to.device;
      dopt.name = "calfree twin (" + setup->plugin("robot").name + ")";
      dopt.faults = opts->faults;
      dopt.baud = opts->baud;
      dopt.latency_s = opts->latency_s;
      dopt.move_speed_mm_s = opts->move_speed_mm_s;
      std::uint64_t homes = 0;  // draws of --target-on-home so far
      auto place_random = [&] {
        // the robot is at home here (the mount pose the cameras see targets from)
        Rng rng(episode_seed(opts->target_seed, homes++));
        const Vec3 p = engine::sample_target(*setup, *robot, rng);
        scene->set_target(p);
        return p;
      };
      if (opts->target_on_home) {
        // check the targets box now (ConfigError, exit 2) and place the first ball
        robot->home();
        place_random();
        dopt.after_home = [&](const MoveResult& r) {
          if (r.status != MoveStatus::Reached && r.status != MoveStatus::Clamped) return;
          const Vec3 p = place_random();
          spdlog::info("twin: home #{}: target ball placed at ({:.1f}, {:.1f}, {:.1f}) mm",
                       homes - 1, p.x(), p.y(), p.z());
        };
      }
      const Vec3 first_target = scene->target();  // read before the device thread runs
      twin::HardwareTwin hw(*robot, vision.get(), to);
      const twin::PtyLink& link = hw.link();
      twin::MjpegServer* server = hw.server();
      hw.start();
      twin::SerialDevice& device = hw.device();

      if (opts->faults.any()) spdlog::warn("twin: fault injection is on");
      spdlog::info("twin: serial device '{}' at {} -> {}", dopt.name, link.link_path(),
                   link.slave_path());
      if (opts->json) {
        nlohmann::json cams = nlohmann::json::array();
        if (server)
          for (int i = 0; i < 2; ++i) cams.push_back(server->stream_url(i));
        print_json({{"serial_link", link.link_path()},
                    {"device", link.slave_path()},
                    {"cameras", cams},
                    {"truth", server ? nlohmann::json(server->truth_url()) : nlohmann::json()},
                    {"target_mm", to_json(first_target)},
                    {"target_on_home", opts->target_on_home}});
      } else {
        std::printf("serial link: %s -> %s\n", link.link_path().c_str(), link.slave_path().c_str());
        if (server)
          for (int i = 0; i < 2; ++i)
            std::printf("camera %c: %s\n", 'A' + i, server->stream_url(i).c_str());
        if (server) std::printf("truth: %s (loopback clients only)\n", server->truth_url().c_str());
        std::fflush(stdout);
      }

      g_stop = false;
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      const auto start = std::chrono::steady_clock::now();
      bool told_closed = false;
      while (!g_stop) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (opts->duration_s > 0 &&
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
                opts->duration_s)
          break;
        if (!device.connected() && !told_closed) {
          spdlog::warn("twin: the serial line is closed; cameras keep running until stopped");
          told_closed = true;
        }
      }
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      hw.stop();
      const auto c = device.counters();
      spdlog::info("twin: served {} frames, {} moves ({} retransmissions answered from cache)",
                   c.frames, c.executed_moves, c.retransmits_served);
      if (opts->faults.any())
        spdlog::info(
            "twin: faults injected: {} replies dropped, {} corrupted, {} after noise, {} delayed",
            c.dropped, c.corrupted, c.noisy, c.delayed);
      return 0;
    };
  });
}

}  // namespace calfree::cli
