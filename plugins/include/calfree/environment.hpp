// The Environment: the only way a learner observes and moves during an episode. It counts moves
// and observations, records the tip locus and J at every step (the trace), enforces the
// episode's budget, and stops the episode (EpisodeStopped) on a robot fault or a spent budget.
// A target out of view does not stop it: observe() returns a View with complete = false, and
// the learner decides (move back, give up).
// Every learner therefore works on every backend, simulated or real.
//
// The engine makes one Environment per episode, for the thread that runs it; observe() and
// move_by() block for the vision and the robot. Units: mm in the robot base frame, px, s.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/robot.hpp>
#include <calfree/truth.hpp>
#include <calfree/vision.hpp>

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace calfree {

// Thrown by Environment when the episode cannot go on: budget spent, robot fault. The engine
// catches it and reports a failed episode; learners let it pass (or throw it themselves when
// they give up on a target lost for good).
class EpisodeStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct EpisodeLimits {
  int max_moves = 300;         // moves per episode (each move_by counts one)
  int max_observations = 600;  // observations per episode
};

// One observation, with what the grid makes of it.
struct View {
  Observation obs;
  bool complete = false;  // both markers in both cameras
  Key key;                // valid only when complete
  double J = 0;           // d1 + d2, px; valid only when complete
};

// The end condition for `view` the built-in learners use: J must fall below stop_ball times the
// target ball's image radius in A plus in B (MarkerSighting::radius_px; image data only, no
// calibration), so the threshold follows the ball's depth; with stop_ball = 0, or where the
// vision backend reports no radius, below the fixed stop_J_px.
double stop_threshold(const View& view, double stop_J_px, double stop_ball);

struct TraceStep {
  int index = 0;
  double time_s = 0;
  Vec3 tip_mm = Vec3::Zero();  // robot's own tip position, base frame
  bool complete = false;
  double J = 0;
  Key key;
  Vec4 offsets_px = Vec4::Zero();  // target minus tip, A then B, px; valid only when complete
  double target_radius_px = 0;     // the ball's image radius in A plus in B, px (0: unknown)
  // How the move that led here ended (Reached when no move came before this observation).
  MoveStatus move_status = MoveStatus::Reached;
  std::string action;  // what led here: "start", "database", "neighbour", "perturb", "update",
                       // "return", ...
};

class Environment {
 public:
  // `truth`, where the engine has one (hardware with `truth.url`), backs true_error_mm() on a
  // robot without a simulated scene; it must outlive the Environment.
  Environment(Robot& robot, Vision& vision, const CameraRig& rig, EpisodeLimits limits = {},
              GroundTruth* truth = nullptr);

  // Observes and records a trace step labelled `action`. Throws EpisodeStopped when the
  // observation budget is spent.
  const View& observe(const std::string& action = "observe");
  // The last observation (observe() must have been called once).
  const View& last() const;
  // Moves the tip; counts one move. Throws EpisodeStopped when the move budget is spent or the
  // robot faulted. Other statuses (clamped, unreachable, timeout, collision) are returned.
  MoveResult move_by(const Vec3& delta_mm);
  // The robot's own tip position in its base frame (known to any servo controller; no camera
  // calibration is involved).
  Vec3 tip_mm();

  int moves() const { return moves_; }
  int observations() const { return observations_; }
  const std::vector<TraceStep>& trace() const { return trace_; }
  const Grid& grid() const { return grid_; }
  const EpisodeLimits& limits() const { return limits_; }
  // For reports only (learners must not use it): distance tip marker to target centre, mm, from
  // the simulated scene, else from the engine's ground truth (GroundTruth::read, which may
  // throw BackendError); nullopt on hardware without one.
  std::optional<double> true_error_mm();
  // Simulation only, for the `calibrated` oracle of `calfree compare`, which stands for a system
  // with calibrated cameras (the learners of this framework must not use them): the true camera
  // models and the simulated scene (its mount pose: the hand-eye transform and the arm's
  // kinematics). nullptr on hardware.
  const CameraRig& true_rig() const { return rig_; }
  SimScene* true_scene() { return robot_.scene(); }

 private:
  Robot& robot_;
  Vision& vision_;
  CameraRig rig_;
  Grid grid_;
  EpisodeLimits limits_;
  GroundTruth* truth_;
  int moves_ = 0;
  int observations_ = 0;
  MoveStatus last_move_ = MoveStatus::Reached;
  std::optional<View> last_;
  std::vector<TraceStep> trace_;
};

}  // namespace calfree
