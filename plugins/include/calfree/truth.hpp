// GroundTruth: where the tip and the target really are, from outside the control loop (the
// simulation's scene, `calfree twin`'s /truth, a motion-capture system). Only for the error
// figures of reports (reach, eval, track): no learner and no control decision may use it, since
// a real rig has no such oracle. The engine hands one to the Environment when the config names
// one (section `truth`, docs/config.md); a simulated robot's scene is its own ground truth.
#pragma once

#include <calfree/robot.hpp>
#include <calfree/types.hpp>

#include <optional>
#include <string>

namespace calfree {

struct TruthSample {
  double time_s = 0;              // on the clock of the source (the twin: its robot time), s
  Vec3 tip_mm = Vec3::Zero();     // centre of the tip marker, robot base frame, mm
  Vec3 target_mm = Vec3::Zero();  // centre of the target ball, robot base frame, mm
  double error_mm() const { return (tip_mm - target_mm).norm(); }
};

class GroundTruth {
 public:
  virtual ~GroundTruth() = default;
  // The truth now. Blocking (a network round trip at most); throws BackendError when the source
  // cannot answer. Called from the thread that runs the episode.
  virtual TruthSample read() = 0;
  // Where the truth comes from, for reports ("http://127.0.0.1:8090/truth").
  virtual std::string source() const = 0;
};

// Where the tip and the target really are: from the robot's simulated scene where it has one
// (time_s NaN: the robot is not asked), else from `truth` (which may throw BackendError), else
// nullopt (hardware without a source of truth). The one place reports take the truth from.
std::optional<TruthSample> true_state(Robot& robot, GroundTruth* truth);

}  // namespace calfree
