#include <calfree/engine/episode.hpp>
#include <calfree/engine/sections.hpp>
#include <calfree/scene.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace calfree::engine {

namespace {

void fail(EpisodeRun& run, const std::string& why) {
  run.failed = true;
  run.result.success = false;
  run.result.samples.clear();
  run.result.message = why;
}

}  // namespace

PlaceTarget fixed_target(const std::optional<Vec3>& target) {
  return [target](Robot&) { return target; };
}

PlaceTarget drawn_target(const Setup& setup, Rng& rng) {
  return [&setup, &rng](Robot& robot) -> std::optional<Vec3> {
    if (!robot.scene()) return std::nullopt;
    return sample_target(setup, robot, rng);
  };
}

DatabaseReacher& database_reacher(const Setup& setup, Session& session, const std::string& what) {
  if (DatabaseReacher* reacher = session.learner->database_reacher()) return *reacher;
  throw ConfigError(
      what +
      " needs a learner that reaches from the database alone "
      "(calfree::DatabaseReacher, learner.hpp); learner plugin '" +
      setup.plugin("learner").name +
      "' has none: set learner.plugin to one that has (neighbour_spsa, database_only)");
}

EpisodeRun run_episode(const Setup& setup, Session& session, const Database& db, Rng& rng,
                       const PlaceTarget& place, std::optional<int> reach_moves) {
  EpisodeRun run;
  Robot& robot = *session.robot;
  // the SDK checks what the plugins return (robot.hpp, vision.hpp, learner.hpp): a NaN, a marker
  // outside its image or a sample no image gives is a PluginFault, which fails this episode
  Environment env(robot, *session.vision, setup.rig(), setup.section<EpisodeSection>().limits,
                  session.truth.get());
  try {
    const MoveResult home = robot.home();
    if (home.status == MoveStatus::Fault)
      throw EpisodeStopped("robot fault at home: " + home.message);
    const std::optional<Vec3> target = place ? place(robot) : std::nullopt;
    if (target) {
      SimScene* scene = robot.scene();
      if (!scene)
        throw ConfigError("a target position needs a simulated robot; this robot has none");
      scene->set_target(*target);
      run.target = target;
    }
    run.result = reach_moves ? database_reacher(setup, session, "eval").reach(env, db, *reach_moves)
                             : session.learner->run(env, db, rng);
  } catch (const ConfigError&) {
    throw;  // bad input, not an episode failure
  } catch (const BackendError& e) {
    // the device (arm, camera, line) failed: no later episode can run, so the job stops here,
    // like at a robot fault
    fail(run, e.what());
    run.robot_fault = std::string("device failure: ") + e.what();
  } catch (const std::exception& e) {
    // anything else a plugin throws (a simulated plugin's bug, a refused non-finite move, a
    // PluginFault: a result the SDK refused) ends this episode only
    fail(run, e.what());
  }
  try {
    robot.stop();
    if (run.robot_fault.empty()) {
      const std::string fault = robot.state().fault;
      if (!fault.empty()) run.robot_fault = "robot fault: " + fault;
    }
  } catch (const PluginFault& e) {
    // a state() the SDK refused (a NaN tip): the episode fails, the next one homes the robot
    if (!run.failed) fail(run, e.what());
  } catch (const std::exception& e) {
    // stop() and state() promise not to throw; a robot that does cannot be trusted any further
    if (!run.failed) fail(run, e.what());
    if (run.robot_fault.empty()) run.robot_fault = std::string("robot failure: ") + e.what();
  }
  run.result.moves = env.moves();
  run.result.observations = env.observations();
  if (std::isnan(run.result.tip_error_mm))
    if (auto e = env.true_error_mm()) run.result.tip_error_mm = *e;
  run.trace = env.trace();
  if (run.failed) spdlog::debug("episode failed: {}", run.result.message);
  return run;
}

std::optional<std::pair<Vec3, Vec3>> workspace_box(const Params& robot) {
  if (!robot.has("workspace.min_mm") || !robot.has("workspace.max_mm")) return std::nullopt;
  return std::pair{robot.vec3("workspace.min_mm"), robot.vec3("workspace.max_mm")};
}

Vec3 box_corner(const Vec3& lo, const Vec3& hi, int k) {
  return Vec3((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? hi.z() : lo.z());
}

std::vector<std::string> reach_warnings(const Setup& setup, const std::optional<Vec3>& home_tip) {
  std::vector<std::string> out;
  if (!setup.config().sections().count("robot")) return out;  // nothing to reach with
  const auto& [lo, hi] = setup.section<TargetsSection>();
  const Params& r = setup.params("robot");
  auto text = [](const Vec3& v) { return fmt::format("({:g}, {:g}, {:g})", v.x(), v.y(), v.z()); };
  if (const auto box = workspace_box(r)) {
    const auto& [wlo, whi] = *box;
    if ((lo.array() < wlo.array()).any() || (hi.array() > whi.array()).any())
      out.push_back(fmt::format(
          "targets box {} - {} mm reaches beyond robot.workspace {} - {} mm: moves there are "
          "clamped",
          text(lo), text(hi), text(wlo), text(whi)));
  }
  if (home_tip && r.has("max_move_mm")) {
    double far = 0;
    for (int c = 0; c < 8; ++c) far = std::max(far, (box_corner(lo, hi, c) - *home_tip).norm());
    const double max_move = r.number("max_move_mm");
    if (far > max_move)
      out.push_back(fmt::format(
          "targets box reaches {:.0f} mm from the home tip {} mm, beyond robot.max_move_mm "
          "({:g} mm): database moves there are clamped or refused",
          far, text(*home_tip), max_move));
  }
  return out;
}

bool ball_in_image(const CameraModel& cam, const Pose& mount, const Vec3& target,
                   double radius_mm) {
  const auto px = cam.project(mount, target);
  if (!px) return false;
  const Vec3 in_cam = (mount * cam.mount).inverse() * target;
  const double r_px = cam.focal_px() * radius_mm / in_cam.z();
  return cam.in_image(*px, r_px + 1.0);
}

bool target_in_view(const CameraRig& rig, const Pose& mount, const Vec3& target, double radius_mm) {
  for (const auto& cam : rig.cameras)
    if (!ball_in_image(cam, mount, target, radius_mm)) return false;
  return true;
}

ImagePoint image_point(const CameraModel& camera, const Pose& mount, const Vec3& point_mm) {
  ImagePoint p;
  const auto px = camera.project(mount, point_mm);
  if (!px) {
    p.where = "behind the camera";
    return p;
  }
  p.px = *px;
  p.in_front = true;
  const std::string edges = camera.edges_crossed(*px, *px);
  p.where = edges.empty() ? "in the image" : "outside, past the " + edges;
  return p;
}

RigReport explain_rig(const Setup& setup, SimScene& scene, const Vec3& home_tip, int grid) {
  RigReport r;
  const CameraRig& rig = setup.rig();
  const Pose mount = scene.mount_pose();
  r.tip_mm = scene.tip_marker();
  r.grid = grid;
  for (int c = 0; c < 2; ++c) r.tip[c] = image_point(rig.cameras[c], mount, r.tip_mm);
  r.hand_eye = r.tip[0].where == "in the image" && r.tip[1].where == "in the image";
  const auto& [lo, hi] = setup.section<TargetsSection>();
  for (int k = 0; k < 8; ++k) {
    r.corners_mm[k] = box_corner(lo, hi, k);
    for (int c = 0; c < 2; ++c)
      r.corners[k][c] = image_point(rig.cameras[c], mount, r.corners_mm[k]);
  }
  // one move's limits, as reach_warnings names them
  const Params& robot = setup.params("robot");
  const auto workspace = workspace_box(robot);
  // (infinite where the robot section has none; GCC 12 misreads an optional here)
  const double max_move = robot.has("max_move_mm") ? robot.number("max_move_mm")
                                                   : std::numeric_limits<double>::infinity();
  if (robot.has("max_move_mm")) r.reach_limits = fmt::format("robot.max_move_mm {:g} mm", max_move);
  if (workspace)
    r.reach_limits += std::string(r.reach_limits.empty() ? "" : ", ") + "robot.workspace";
  const double radius = scene.target_radius_mm();
  int seen[2] = {0, 0}, both = 0, reached = 0, usable = 0;
  const int n = std::max(grid, 2);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Vec3 f(i, j, k);
        const Vec3 p = lo + (hi - lo).cwiseProduct(f / (n - 1));
        const bool a = ball_in_image(rig.cameras[0], mount, p, radius);
        const bool b = ball_in_image(rig.cameras[1], mount, p, radius);
        const bool reach = (p - home_tip).norm() <= max_move &&
                           (!workspace || ((p.array() >= workspace->first.array()).all() &&
                                           (p.array() <= workspace->second.array()).all()));
        seen[0] += a;
        seen[1] += b;
        both += a && b;
        reached += reach;
        usable += a && b && reach;
      }
  const double total = static_cast<double>(n) * n * n;
  r.seen_share = {seen[0] / total, seen[1] / total};
  r.view_share = both / total;
  r.reach_share = reached / total;
  r.usable_share = usable / total;
  return r;
}

Vec3 sample_target(const Setup& setup, Robot& robot, Rng& rng) {
  SimScene* scene = robot.scene();
  if (!scene) throw ConfigError("drawing targets needs a simulated robot; this robot has no scene");
  const auto& [lo, hi] = setup.section<TargetsSection>();  // in order: check_engine_section
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Pose mount = scene->mount_pose();
  for (int attempt = 0; attempt < 10000; ++attempt) {
    Vec3 p;
    for (int i = 0; i < 3; ++i) p[i] = lo[i] + u(rng) * (hi[i] - lo[i]);
    if (target_in_view(setup.rig(), mount, p, scene->target_radius_mm())) return p;
  }
  setup.params("targets").fail(
      "min_mm", "no point of the targets box is in view of both cameras from the home pose");
}

Params adapt_params(const Setup& setup, const std::string& section, const PluginInfo& plugin) {
  Params out(section);
  const Params* from = setup.config().sections().count(section) ? &setup.params(section) : nullptr;
  for (const auto& spec : plugin.schema()) {
    if (from && from->has(spec.key) &&
        from->entries().at(spec.key).value.index() ==
            spec.fallback.value_or(ParamValue{}).index()) {
      out.set(spec.key, from->entries().at(spec.key));
    } else if (spec.fallback) {
      out.set(spec.key, Params::Entry{*spec.fallback, "default", ""});
    } else {
      throw ConfigError(setup.config().name() + ": " + section + " plugin '" + plugin.name +
                        "' needs key '" + spec.key + "'");
    }
  }
  return out;
}

}  // namespace calfree::engine
