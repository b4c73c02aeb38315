#include <calfree/environment.hpp>
#include <calfree/scene.hpp>

#include <limits>

namespace calfree {

Environment::Environment(Robot& robot, Vision& vision, const CameraRig& rig, EpisodeLimits limits,
                         GroundTruth* truth)
    : robot_(robot), vision_(vision), rig_(rig), grid_(rig), limits_(limits), truth_(truth) {}

double stop_threshold(const View& view, double stop_J_px, double stop_ball) {
  const double r = view.complete ? view.obs.target_radius_sum_px() : 0.0;
  return stop_ball > 0 && r > 0 ? stop_ball * r : stop_J_px;
}

const View& Environment::observe(const std::string& action) {
  if (observations_ >= limits_.max_observations)
    throw EpisodeStopped("observation budget of " + std::to_string(limits_.max_observations) +
                         " spent");
  ++observations_;
  View v;
  v.obs = vision_.observe();
  v.complete = v.obs.complete();
  if (v.complete) {
    const auto& a = v.obs.cameras[0];
    const auto& b = v.obs.cameras[1];
    v.key = grid_.key(a.tip.px, a.target.px, b.tip.px, b.target.px);
    v.J = v.obs.J();
  }
  last_ = v;
  TraceStep step;
  step.index = static_cast<int>(trace_.size());
  step.time_s = v.obs.time_s;
  step.tip_mm = robot_.state().tip_mm;
  step.complete = v.complete;
  step.J = v.J;
  step.key = v.key;
  if (v.complete) step.offsets_px = v.obs.offsets_px();
  step.target_radius_px = v.obs.target_radius_sum_px();
  step.move_status = last_move_;
  last_move_ = MoveStatus::Reached;
  step.action = action;
  trace_.push_back(std::move(step));
  return *last_;
}

const View& Environment::last() const {
  if (!last_) throw std::logic_error("Environment::last() before the first observe()");
  return *last_;
}

MoveResult Environment::move_by(const Vec3& delta_mm) {
  if (moves_ >= limits_.max_moves)
    throw EpisodeStopped("move budget of " + std::to_string(limits_.max_moves) + " spent");
  ++moves_;
  MoveResult r = robot_.move_by(delta_mm);
  last_move_ = r.status;
  if (r.status == MoveStatus::Fault) throw EpisodeStopped("robot fault: " + r.message);
  return r;
}

Vec3 Environment::tip_mm() { return robot_.state().tip_mm; }

std::optional<TruthSample> true_state(Robot& robot, GroundTruth* truth) {
  // the robot is not asked for its clock: state() of a failed device throws, and a report
  // after the failure still wants the scene's distance
  if (SimScene* scene = robot.scene())
    return TruthSample{std::numeric_limits<double>::quiet_NaN(), scene->tip_marker(),
                       scene->target()};
  if (truth) return truth->read();
  return std::nullopt;
}

std::optional<double> Environment::true_error_mm() {
  if (const auto t = true_state(robot_, truth_)) return t->error_mm();
  return std::nullopt;
}

}  // namespace calfree
