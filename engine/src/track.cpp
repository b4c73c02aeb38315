#include <calfree/engine/aim.hpp>
#include <calfree/engine/ball_filter.hpp>
#include <calfree/engine/episode.hpp>
#include <calfree/engine/progress.hpp>
#include <calfree/engine/recovery.hpp>
#include <calfree/engine/runs.hpp>
#include <calfree/engine/tip_memory.hpp>
#include <calfree/engine/trajectory.hpp>
#include <calfree/scene.hpp>
#include <calfree/vision/live_view.hpp>
#include <calfree/vision/recorder.hpp>

#include <spdlog/spdlog.h>

#include <array>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace calfree::engine {
namespace {

// lost_why's entry for the cycles whose observation the SDK refused (a PluginFault of the vision)
constexpr const char* kVisionFault = "a vision plugin fault (an observation the SDK refused)";

}  // namespace

TrackSummary track(const Setup& setup, const Database& db, const TrackOptions& options) {
  const auto& cfg = setup.section<TrackSection>();
  const double duration = options.duration_s ? *options.duration_s : cfg.duration_s;
  const double period = 1.0 / cfg.rate_hz;
  const double warmup = cfg.warmup_s;
  BallFilter ball(cfg.smoothing_s);
  // when the view of the last database reading the filter took was seen: the frames' own time
  // where the vision stamps them (the gaps between camera frames, not the loop's), else robot time
  double last_reading_s = 0;
  const std::string& on_miss = cfg.on_miss;
  const bool neighbour = on_miss == "neighbour";
  const int window = cfg.search_window;
  Session session = setup.make_session();
  // on_miss: learner, the learner's streaming optimiser (learner.hpp's capability)
  std::unique_ptr<StreamingOptimiser> spsa;
  if (on_miss == "learner") {
    spsa = session.learner->streaming_optimiser(static_cast<std::uint64_t>(cfg.path.seed),
                                                cfg.settle_s);
    if (!spsa)
      throw ConfigError(
          "track.on_miss: learner needs a learner with a streaming optimiser (learner "
          "plugin '" +
          setup.plugin("learner").name +
          "' has none; spsa and neighbour_spsa have one): set learner.plugin, or "
          "track.on_miss: neighbour");
  }
  Robot& robot = *session.robot;
  SimScene* scene = robot.scene();
  Trajectory path(cfg.path);
  const Grid grid(setup.rig());

  // what people at the robot see: recordings and the live window (skipped without a display)
  std::unique_ptr<vision::Recorder> frames, video;
  if (!options.save_frames_dir.empty())
    frames = std::make_unique<vision::Recorder>(options.save_frames_dir, vision::RecordFormat::Png);
  if (!options.record_dir.empty())
    video = std::make_unique<vision::Recorder>(options.record_dir, vision::RecordFormat::Video,
                                               cfg.rate_hz);
  std::unique_ptr<vision::LiveView> view;
  if (options.view) view = std::make_unique<vision::LiveView>(setup.rig());

  robot.home();
  const Vec3 home_tip = robot.state().tip_mm;
  const std::string& on_lost = cfg.on_lost;
  Recovery recovery(cfg.recover, home_tip);
  TrackSummary s;
  s.speed_mm_s = cfg.path.speed_mm_s;
  s.truth = truth_source(session);
  TipMemory tips;
  bool warned_no_radius = false;
  // the robot's workspace box, where its section has one: goals beyond it are clamped
  const auto workspace = workspace_box(setup.params("robot"));
  const double t0 = robot.state().time_s;
  // the loop runs for `duration` of robot time: in simulation `cycles` periods; over hardware a
  // cycle lasts as long as the cameras take, so fewer
  const auto cycles = static_cast<std::int64_t>(std::ceil(duration / period));
  Progress progress("track", cycles, options.quiet);
  std::vector<double> compute_ms, errors, Js, skews_ms;
  // per camera: the first and last frame time seen, and how many different frames
  const double none = std::numeric_limits<double>::quiet_NaN();
  std::array<double, 2> first_frame{none, none}, last_frame{none, none};
  std::array<std::int64_t, 2> new_frames{0, 0};
  std::int64_t hits = 0, looked = 0, faulty_views = 0, counted = 0, lost_cycles = 0,
               remembered_cycles = 0;
  for (std::int64_t k = 0; k < cycles; ++k) {
    const double t = static_cast<double>(k) * period;
    const RobotState now = robot.state();
    if (!now.fault.empty()) {
      s.fault = "robot fault: " + now.fault;  // a faulted robot takes no more goals
      break;
    }
    if (now.time_s - t0 >= duration - 0.5 * period) break;
    if (scene) scene->set_target(path.at(t, period));
    const auto c0 = std::chrono::steady_clock::now();
    // a vision plugin's observation the SDK refused (a marker at a non-finite pixel or outside
    // its image) is a lost view for the cycle: nothing of it becomes a key
    Observation obs;
    bool faulty_view = false;
    try {
      obs = session.vision->observe();
    } catch (const PluginFault& e) {
      if (e.kind() != PluginKind::Vision) throw;
      faulty_view = true;
      if (faulty_views++ == 0) spdlog::warn("track: {}", e.what());
    }
    for (std::size_t c = 0; c < 2; ++c) {
      const double f = obs.frame_time_s[c];
      if (!std::isfinite(f) || f == last_frame[c]) continue;
      if (!std::isfinite(first_frame[c])) first_frame[c] = f;
      last_frame[c] = f;
      ++new_frames[c];
    }
    if (std::isfinite(obs.frame_time_s[0]) && std::isfinite(obs.frame_time_s[1]))
      skews_ms.push_back(1e3 * std::abs(obs.frame_time_s[0] - obs.frame_time_s[1]));
    if (frames) frames->write(*session.vision);
    if (video) video->write(*session.vision);
    if (view && view->active() && !view->show(*session.vision, obs)) view.reset();  // closed
    const RobotState state = robot.state();
    if (!state.fault.empty()) {
      s.fault = "robot fault: " + state.fault;  // a faulted robot takes no more goals
      break;
    }
    TrackSample sample;
    sample.time_s = state.time_s - t0;
    const double seen_now = std::isfinite(obs.frame_time_s[0] + obs.frame_time_s[1])
                                ? 0.5 * (obs.frame_time_s[0] + obs.frame_time_s[1])
                                : sample.time_s;
    sample.tip_mm = state.tip_mm;
    sample.J = std::numeric_limits<double>::quiet_NaN();
    const bool remembered = cfg.remember_tip && tips.fill(obs) > 0 && obs.complete();
    if (obs.complete()) {
      recovery.seen();
      sample.J = obs.J();
      ++looked;
      const Vec4 offsets = aimed_past(obs, cfg.aim);
      if (cfg.aim > 0 && !warned_no_radius && !(obs.target_radius_sum_px() > 0)) {
        warned_no_radius = true;
        spdlog::warn(
            "track: the vision reports no ball radius in camera {}; track.aim adds nothing "
            "there",
            obs.cameras[0].target.radius_px > 0   ? "B"
            : obs.cameras[1].target.radius_px > 0 ? "A"
                                                  : "A or B");
      }
      const Key query = grid.key(offsets);
      std::optional<Answer> answer;
      if (spsa && spsa->busy()) {
        sample.lookup = 's';
        if (auto goal = spsa->step(state.tip_mm, sample.J, sample.time_s)) robot.set_goal(*goal);
      } else if ((answer = db.answer(query, offsets, neighbour ? window : 0))) {
        sample.lookup = answer->distance == 0 ? 'h' : 'n';
        if (answer->distance == 0) ++hits;
        const Vec3 goal = state.tip_mm + answer->deviation_mm;
        if (workspace && ((goal.array() < workspace->first.array()).any() ||
                          (goal.array() > workspace->second.array()).any()))
          ++s.clamped_goals;
        // stream the goal and go on: no waiting for the arm to settle
        robot.set_goal(ball.update(goal, seen_now - last_reading_s));
        last_reading_s = seen_now;
      } else if (spsa) {
        sample.lookup = 's';
        robot.set_goal(spsa->start(state.tip_mm, sample.J, sample.time_s));
      }
    } else {
      sample.lookup = 'l';
      // an SPSA iteration under way goes back to where it started, where both cameras saw the
      // ball; otherwise recovery.hpp says why backing off; `hold` keeps the last goal
      const bool spsa_busy = spsa && spsa->busy();
      if (spsa_busy) {
        if (auto goal = spsa->step(state.tip_mm, sample.J, sample.time_s)) robot.set_goal(*goal);
      }
      const Vec3 recover = recovery.lost(ball, seen_now - last_reading_s, state.tip_mm);
      if (on_lost == "recover" && !spsa_busy) robot.set_goal(recover);
      if (on_lost == "home") robot.set_goal(home_tip);
    }
    compute_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count());
    // the loop's pace: one period per cycle. In simulation the robot's time passes only here;
    // on hardware it passed while the cameras delivered too, and waiting out a whole period
    // more would make the loop miss frames (the next observation wants one newer than itself)
    robot.advance(std::max(0.0, period - (state.time_s - now.time_s)));
    if (const auto truth = true_state(robot, session.truth.get())) {
      sample.ball_mm = truth->target_mm;
      sample.error_mm = truth->error_mm();
    } else {
      sample.ball_mm = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
      sample.error_mm = std::numeric_limits<double>::quiet_NaN();
    }
    if (sample.time_s >= warmup) {
      if (std::isfinite(sample.error_mm)) errors.push_back(sample.error_mm);
      if (std::isfinite(sample.J)) Js.push_back(sample.J);
      ++counted;
      if (remembered) ++remembered_cycles;
      if (sample.lookup == 'l') {
        ++lost_cycles;
        if (faulty_view)
          ++s.lost_why[kVisionFault];
        else
          for (const std::string& why : unseen_markers(obs, true)) ++s.lost_why[why];
      }
    }
    s.samples.push_back(sample);
    if (k % 50 == 0)
      progress.update(std::min(cycles, static_cast<std::int64_t>(sample.time_s / period)));
  }
  robot.stop();
  progress.update(cycles);
  progress.finish();
  s.cycles = static_cast<std::int64_t>(s.samples.size());
  const double robot_time = robot.state().time_s - t0;
  s.loop_hz = robot_time > 0 ? static_cast<double>(s.cycles) / robot_time : 0;
  s.cycle_ms = percentile(compute_ms, 0.5);
  s.frame_skew_ms = percentile(skews_ms, 0.5);
  for (std::size_t c = 0; c < 2; ++c) {
    const double span = last_frame[c] - first_frame[c];
    if (new_frames[c] > 1 && span > 0) {
      const double fps = static_cast<double>(new_frames[c] - 1) / span;
      s.camera_fps = std::isfinite(s.camera_fps) ? std::min(s.camera_fps, fps) : fps;
    }
  }
  double sum = 0;
  for (double e : errors) sum += e;
  s.mean_error_mm = errors.empty() ? std::nan("") : sum / static_cast<double>(errors.size());
  s.p95_error_mm = percentile(errors, 0.95);
  sum = 0;
  for (double j : Js) sum += j;
  s.mean_J = Js.empty() ? std::nan("") : sum / static_cast<double>(Js.size());
  const auto share = [](std::int64_t part, std::int64_t whole) {
    return whole ? static_cast<double>(part) / static_cast<double>(whole) : 0.0;
  };
  s.lost_fraction = share(lost_cycles, counted);
  s.tip_remembered_fraction = share(remembered_cycles, counted);
  s.losses = recovery.losses();
  s.recoveries = recovery.recoveries();
  s.db_hit_rate = share(hits, looked);
  return s;
}

}  // namespace calfree::engine
