#include <calfree/engine/conformance.hpp>
#include <calfree/engine/episode.hpp>
#include <calfree/engine/sections.hpp>
#include <calfree/environment.hpp>
#include <calfree/scene.hpp>
#include <calfree/types.hpp>

#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>

namespace calfree::engine {
namespace {

// How far a tip may be from where it should be, mm: what settling, a servo's resolution and a
// backend's own noise leave (a check for the move itself, not its precision).
constexpr double kTipToleranceMm = 2.0;
// The small move of the move and goal checks, mm: inside any workspace worth the name, large
// enough that moving and not moving differ by more than the tolerance.
const Vec3 kSmallMoveMm(10, 0, 0);

std::string text(const Vec3& v) {
  return fmt::format("({:.2f}, {:.2f}, {:.2f}) mm", v.x(), v.y(), v.z());
}

// What a check found: "" passed, else what was wrong.
struct Outcome {
  bool passed;
  std::string detail;
};
Outcome pass(std::string detail = "") { return {true, std::move(detail)}; }
Outcome fail(std::string detail) { return {false, std::move(detail)}; }

// Runs one check; an exception it lets out fails it, named.
template <typename F>
void run(std::vector<Check>& out, const std::string& name, F&& check) {
  try {
    Outcome o = check();
    out.push_back({name, o.passed, std::move(o.detail)});
  } catch (const std::exception& e) {
    out.push_back({name, false, std::string("threw: ") + e.what()});
  } catch (...) {
    out.push_back({name, false, "threw something that is not a std::exception"});
  }
}

// What is wrong with a state (non-finite numbers), "" when nothing is.
std::string bad_state(const RobotState& s) {
  if (!s.tip_mm.allFinite()) return "state() tip is not finite: " + text(s.tip_mm);
  for (std::size_t i = 0; i < s.joints.size(); ++i)
    if (!std::isfinite(s.joints[i])) return fmt::format("state() joint {} is not finite", i);
  if (!std::isfinite(s.time_s)) return "state() time_s is not finite";
  return "";
}

// A move_by or home() result that is not Reached/Clamped, or reports a non-finite tip.
std::string bad_move(const char* call, const MoveResult& r) {
  if (!r.ok())
    return fmt::format("{} returned {}{}{}", call, to_string(r.status),
                       r.message.empty() ? "" : ": ", r.message);
  if (!r.tip_mm.allFinite())
    return fmt::format("{} reports a non-finite tip {}", call, text(r.tip_mm));
  return "";
}

}  // namespace

bool all_passed(const std::vector<Check>& checks) {
  for (const Check& c : checks)
    if (!c.passed) return false;
  return true;
}

std::vector<Check> check_robot(Robot& robot) {
  std::vector<Check> out;
  run(out, "robot.home", [&] {
    const MoveResult r = robot.home();
    if (std::string why = bad_move("home()", r); !why.empty()) return fail(why);
    const RobotState s = robot.state();
    if (!s.fault.empty()) return fail("home() left a fault: " + s.fault);
    if (std::string why = bad_state(s); !why.empty()) return fail(why);
    if ((s.tip_mm - r.tip_mm).norm() > kTipToleranceMm)
      return fail("home() reports the tip at " + text(r.tip_mm) + ", state() at " + text(s.tip_mm));
    return pass("tip " + text(s.tip_mm));
  });
  run(out, "robot.state", [&] {
    const RobotState s = robot.state();
    if (std::string why = bad_state(s); !why.empty()) return fail(why);
    if (s.moving) return fail("moving after home(), which blocks until the arm has settled");
    return pass(fmt::format("{} joints, time {:.3f} s", s.joints.size(), s.time_s));
  });

  // a tip the arm reached by move_by: the goal of set_goal below, so that goal is reachable
  std::optional<Vec3> start, reached;
  run(out, "robot.move_by", [&] {
    const Vec3 before = robot.state().tip_mm;
    const MoveResult r = robot.move_by(kSmallMoveMm);
    if (std::string why = bad_move("move_by", r); !why.empty()) return fail(why);
    const Vec3 after = robot.state().tip_mm;
    if (!after.allFinite()) return fail("state() tip after move_by is not finite: " + text(after));
    if ((after - r.tip_mm).norm() > kTipToleranceMm)
      return fail("move_by reports the tip at " + text(r.tip_mm) + ", state() at " + text(after));
    // Reached: where it was told; Clamped: where the clamped command says
    const Vec3 expected =
        r.status == MoveStatus::Reached ? Vec3(before + kSmallMoveMm) : r.commanded_mm;
    if ((after - expected).norm() > kTipToleranceMm)
      return fail(fmt::format("move_by {} ({}) took the tip from {} to {}, {:.2f} mm from {}",
                              text(kSmallMoveMm), to_string(r.status), text(before), text(after),
                              (after - expected).norm(), text(expected)));
    start = before;
    reached = after;
    const MoveResult back = robot.move_by(-kSmallMoveMm);
    if (std::string why = bad_move("move_by back", back); !why.empty()) return fail(why);
    return pass(fmt::format("{} moved {:.2f} mm, {}", text(kSmallMoveMm), (after - before).norm(),
                            to_string(r.status)));
  });

  run(out, "robot.advance_zero", [&] {
    const RobotState s0 = robot.state();
    robot.advance(0);
    robot.advance(-1);
    const RobotState s1 = robot.state();
    if (std::string why = bad_state(s1); !why.empty()) return fail(why);
    // hardware's clock runs by itself: a tenth of a second for two calls is generous
    if (s1.time_s < s0.time_s || s1.time_s - s0.time_s > 0.1)
      return fail(fmt::format("advance(0) and advance(-1) took the clock from {:.6f} s to {:.6f} s",
                              s0.time_s, s1.time_s));
    if ((s1.tip_mm - s0.tip_mm).norm() > kTipToleranceMm)
      return fail("advance(0) moved the tip from " + text(s0.tip_mm) + " to " + text(s1.tip_mm));
    return pass();
  });
  run(out, "robot.advance_nan", [&] {
    for (const double dt :
         {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      try {
        robot.advance(dt);
        return fail(fmt::format("advance({}) was accepted", dt));
      } catch (const std::invalid_argument&) {
      }
    }
    const RobotState s = robot.state();
    if (std::string why = bad_state(s); !why.empty()) return fail("after advance(NaN): " + why);
    return pass("refused with std::invalid_argument");
  });
  run(out, "robot.advance", [&] {
    const double t0 = robot.state().time_s;
    robot.advance(0.05);
    const RobotState s = robot.state();
    if (std::string why = bad_state(s); !why.empty()) return fail(why);
    if (s.time_s - t0 < 0.05 - 1e-6)
      return fail(
          fmt::format("advance(0.05) took the clock from {:.6f} s to {:.6f} s", t0, s.time_s));
    return pass(fmt::format("clock {:.3f} -> {:.3f} s", t0, s.time_s));
  });

  run(out, "robot.set_goal", [&] {
    if (!reached) return fail("no reachable goal: robot.move_by failed");
    const Vec3 goal = *reached;
    const RobotState s0 = robot.state();
    const double d0 = (goal - s0.tip_mm).norm();
    robot.set_goal(goal);
    robot.advance(0.01);
    const RobotState s1 = robot.state();
    if (std::string why = bad_state(s1); !why.empty()) return fail(why);
    const double d1 = (goal - s1.tip_mm).norm();
    if (d1 > kTipToleranceMm && !s1.moving)
      return fail(
          fmt::format("{:.2f} mm from the goal after advance(0.01) and not reporting moving", d1));
    // then it gets there and stops moving, within a few seconds of robot time. Not "closer after
    // advance(0.01)": a device's dead time (a serial line, its controller's cycle, a loaded
    // machine under `calfree twin`) may keep the tip where it is for longer, moving all the same
    RobotState s = s1;
    double t = 0.01;
    for (; t < 5 && (s.moving || (goal - s.tip_mm).norm() > kTipToleranceMm); t += 0.02) {
      robot.advance(0.02);
      s = robot.state();
      if (std::string why = bad_state(s); !why.empty()) return fail(why);
    }
    if (!s.fault.empty()) return fail("faulted travelling to the goal: " + s.fault);
    if ((goal - s.tip_mm).norm() > kTipToleranceMm || s.moving)
      return fail(fmt::format("after {:.1f} s the tip is {:.2f} mm from the goal {}{}", t,
                              (goal - s.tip_mm).norm(), text(goal),
                              s.moving ? ", still moving" : ""));
    return pass(fmt::format("{:.2f} mm in {:.2f} s", d0, t));
  });
  run(out, "robot.stop", [&] {
    // stopped mid-travel: drops the goal, idempotent, not moving, no fault
    const Vec3 goal = start ? *start : robot.state().tip_mm + kSmallMoveMm;
    robot.set_goal(goal);
    robot.advance(0.01);
    robot.stop();
    robot.stop();
    const RobotState s0 = robot.state();
    if (std::string why = bad_state(s0); !why.empty()) return fail(why);
    if (s0.moving) return fail("still moving after stop()");
    if (!s0.fault.empty()) return fail("stop() left a fault: " + s0.fault);
    robot.advance(0.2);
    const RobotState s1 = robot.state();
    if ((s1.tip_mm - s0.tip_mm).norm() > kTipToleranceMm)
      return fail("the tip went on toward the dropped goal after stop(): " + text(s0.tip_mm) +
                  " -> " + text(s1.tip_mm));
    const MoveResult r = robot.home();
    if (std::string why = bad_move("home() after stop()", r); !why.empty()) return fail(why);
    robot.stop();
    return pass();
  });
  return out;
}

namespace {
const char* const kCamera[2] = {"camera A", "camera B"};

// What is wrong with one sighting, "" when nothing is.
std::string bad_sighting(const MarkerSighting& m, const CameraModel& cam) {
  if (!m.visible) return m.why.empty() ? "not visible and no why" : "";
  if (!m.px.allFinite())
    return fmt::format("visible at a non-finite pixel ({}, {})", m.px.x(), m.px.y());
  if (!cam.in_image(m.px))
    return fmt::format("visible at ({:.1f}, {:.1f}) px, outside the {} x {} image", m.px.x(),
                       m.px.y(), cam.width, cam.height);
  if (!std::isfinite(m.radius_px) || m.radius_px < 0)
    return fmt::format("visible with radius_px {}", m.radius_px);
  if (!std::isfinite(m.area_px) || m.area_px < 0)
    return fmt::format("visible with area_px {}", m.area_px);
  if (!m.why.empty()) return "visible, yet with a why: " + m.why;
  return "";
}
}  // namespace

std::vector<Check> check_vision(const Setup& setup, Robot& robot, Vision& vision,
                                int observations) {
  std::vector<Check> out;
  const CameraRig& rig = setup.rig();
  std::vector<Observation> seen;
  std::vector<Pose> mounts;  // the mount pose at each observation (simulation)
  std::string placed = "no simulated scene: the target is wherever it is";
  run(out, "vision.observe", [&] {
    const MoveResult home = robot.home();
    if (std::string why = bad_move("the robot's home()", home); !why.empty()) return fail(why);
    SimScene* scene = robot.scene();
    if (scene) {
      Rng rng(1);
      const Vec3 target = sample_target(setup, robot, rng);
      scene->set_target(target);
      placed = "target at " + text(target);
    }
    for (int i = 0; i < observations; ++i) {
      try {
        seen.push_back(vision.observe());
      } catch (const PluginFault& f) {  // the SDK's own checks refused what the plugin returned
        robot.stop();
        return fail(fmt::format("observation {}: {}", i + 1, f.what()));
      }
      if (scene) mounts.push_back(scene->mount_pose());
      // a little elsewhere for the next one: tip and target move in the images
      robot.move_by(i % 2 ? Vec3(-5, 0, 5) : Vec3(5, 0, -5));
    }
    robot.stop();
    return pass(fmt::format("{} observations; {}", seen.size(), placed));
  });
  run(out, "vision.sightings", [&] {
    if (seen.empty()) return fail("no observation: vision.observe failed");
    int visible = 0;
    for (std::size_t i = 0; i < seen.size(); ++i)
      for (int c = 0; c < 2; ++c)
        for (int k = 0; k < 2; ++k) {
          const MarkerSighting& m = k == 0 ? seen[i].cameras[c].tip : seen[i].cameras[c].target;
          if (std::string why = bad_sighting(m, rig.cameras[c]); !why.empty())
            return fail(fmt::format("observation {}: {} in {} {}", i + 1,
                                    k == 0 ? "tip marker" : "target", kCamera[c], why));
          visible += m.visible;
        }
    return pass(fmt::format("{} of {} sightings visible", visible, 4 * seen.size()));
  });
  run(out, "vision.time", [&] {
    if (seen.empty()) return fail("no observation: vision.observe failed");
    for (std::size_t i = 0; i < seen.size(); ++i) {
      const Observation& o = seen[i];
      if (!std::isfinite(o.time_s))
        return fail(fmt::format("observation {}: time_s {}", i + 1, o.time_s));
      if (i > 0 && o.time_s < seen[i - 1].time_s)
        return fail(fmt::format("observation {} at {:.6f} s, before observation {} at {:.6f} s",
                                i + 1, o.time_s, i, seen[i - 1].time_s));
      for (int c = 0; c < 2; ++c)
        if (std::isinf(o.frame_time_s[c]))
          return fail(fmt::format("observation {}: {} frame time is infinite", i + 1, kCamera[c]));
    }
    return pass(fmt::format("{:.3f} .. {:.3f} s", seen.front().time_s, seen.back().time_s));
  });
  if (SimScene* scene = robot.scene()) {
    // the simulated scene says where the tip is: a simulated camera sees it there
    run(out, "vision.tip_in_scene", [&] {
      if (seen.size() != mounts.size() || seen.empty())
        return fail("no observation: vision.observe failed");
      constexpr double kTolPx = 6;
      std::array<int, 2> found{};
      double worst = 0;
      for (std::size_t i = 0; i < seen.size(); ++i)
        for (int c = 0; c < 2; ++c) {
          const MarkerSighting& m = seen[i].cameras[c].tip;
          if (!m.visible) continue;
          const auto px = rig.cameras[c].project(mounts[i], scene->tip_marker());
          if (!px)
            return fail(
                fmt::format("observation {}: tip marker seen in {}, which has it behind the camera",
                            i + 1, kCamera[c]));
          // a sphere's silhouette is centred off its centre's projection, more so the larger
          // it looks: a marker's own apparent radius is allowed besides
          const double off = (m.px - *px).norm();
          if (off > kTolPx + (std::isfinite(m.radius_px) ? m.radius_px : 0))
            return fail(
                fmt::format("observation {}: tip marker seen in {} at ({:.1f}, {:.1f}) px, "
                            "{:.1f} px from where the rig projects it ({:.1f}, {:.1f})",
                            i + 1, kCamera[c], m.px.x(), m.px.y(), off, px->x(), px->y()));
          worst = std::max(worst, off);
          ++found[c];
        }
      for (int c = 0; c < 2; ++c)
        if (!found[c]) return fail(fmt::format("the tip marker was never seen in {}", kCamera[c]));
      return pass(fmt::format("at most {:.2f} px from the projection", worst));
    });
  }
  return out;
}

namespace {
// What is wrong with a learner's result, "" when nothing is.
std::string bad_result(const EpisodeResult& r) {
  switch (r.pattern) {
    case Pattern::Hit:
    case Pattern::Neighbour:
    case Pattern::Cold:
    case Pattern::Miss:
      break;
    default:
      return fmt::format("pattern {} is none of hit, neighbour, cold, miss",
                         static_cast<int>(r.pattern));
  }
  if (r.moves < 0 || r.observations < 0 || r.db_moves < 0 || r.db_moves_limited < 0)
    return "negative counts";
  if (r.db_moves_limited > r.db_moves) return "more limited database moves than database moves";
  if (std::isinf(r.final_J) || r.final_J < 0) return fmt::format("final_J {}", r.final_J);
  if (r.success && !std::isfinite(r.final_J)) return "success without a finite final_J";
  if (!r.deviation_mm.allFinite()) return "deviation_mm not finite: " + text(r.deviation_mm);
  if (std::isinf(r.tip_error_mm) || r.tip_error_mm < 0)
    return fmt::format("tip_error_mm {}", r.tip_error_mm);
  if (!r.first_move.made && r.first_move.success) return "first_move: success without a move";
  return "";
}

std::string bad_sample(const Sample& s, GridSize grid) {
  if (!s.deviation_mm.allFinite()) return "deviation_mm not finite: " + text(s.deviation_mm);
  if (!std::isfinite(s.final_J) || s.final_J < 0) return fmt::format("final_J {}", s.final_J);
  if (std::abs(s.key.ax) > grid.cols || std::abs(s.key.bx) > grid.cols ||
      std::abs(s.key.ay) > grid.rows || std::abs(s.key.by) > grid.rows)
    return fmt::format("key ({}, {}, {}, {}) outside the {} x {} grid", s.key.ax, s.key.ay,
                       s.key.bx, s.key.by, grid.rows, grid.cols);
  if (s.has_offsets && !s.offsets_px.allFinite()) return "offsets_px not finite";
  return "";
}
}  // namespace

std::vector<Check> check_learner(const Setup& setup, Session& session, int episodes) {
  std::vector<Check> out;
  Robot& robot = *session.robot;
  Database db(setup.rig().grid);
  std::vector<EpisodeResult> results;
  run(out, "learner.run", [&] {
    Rng rng(1);
    int stopped = 0;
    for (int e = 0; e < episodes; ++e) {
      const MoveResult home = robot.home();
      if (std::string why = bad_move("the robot's home()", home); !why.empty()) return fail(why);
      if (SimScene* scene = robot.scene()) scene->set_target(sample_target(setup, robot, rng));
      Environment env(robot, *session.vision, setup.rig(), setup.section<EpisodeSection>().limits,
                      session.truth.get());
      try {
        results.push_back(session.learner->run(env, db, rng));
      } catch (const EpisodeStopped&) {
        ++stopped;  // the one exception run() may let out (a budget, a robot fault)
      }
      robot.stop();
      if (!results.empty())
        for (const Sample& s : results.back().samples) db.add(s, e + 1);
    }
    return pass(fmt::format("{} episodes returned, {} stopped by the environment", results.size(),
                            stopped));
  });
  run(out, "learner.result", [&] {
    int reached = 0;
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (std::string why = bad_result(results[i]); !why.empty())
        return fail(fmt::format("episode {}: {}", i + 1, why));
      reached += results[i].success;
    }
    return pass(fmt::format("{} of {} reached", reached, results.size()));
  });
  run(out, "learner.samples", [&] {
    std::size_t n = 0;
    for (std::size_t i = 0; i < results.size(); ++i)
      for (const Sample& s : results[i].samples) {
        if (std::string why = bad_sample(s, setup.rig().grid); !why.empty())
          return fail(fmt::format("episode {}, sample {}: {}", i + 1, n + 1, why));
        ++n;
      }
    return pass(fmt::format("{} samples", n));
  });
  return out;
}

}  // namespace calfree::engine
