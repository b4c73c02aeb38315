// The robot plugin kind: an arm whose tip moves by commanded displacements in its base frame,
// as the paper's servo driver does. Backends: bullet_pa10 (simulation), serial (hardware),
// mock (tests and reading), and plugins built against the SDK.
//
// Thread rules: one Robot is used by one thread at a time. Different Robot objects may be
// used from different threads at once (pretraining runs one per worker).
//
// Time: on hardware time passes by itself; in simulation it passes only inside move_by(),
// home() and advance(). advance(dt) is "let dt seconds of robot time pass": the simulation
// steps its world, hardware sleeps. The tracking loop calls it once per control period, so the
// same loop runs on both.
//
// What the engine calls when: the factory once per session (pretraining: once per worker
// thread, so factories may run in several threads at once); each episode home(), then move_by()
// and state() as the learner asks, then stop(); `calfree track` set_goal() and advance() once
// per control period. Units: tip mm in the base frame (z up), joints rad (prismatic axes mm),
// time s. Errors: a move the arm cannot make is a MoveStatus, never an exception; a failed
// device (lost line, dead controller) throws BackendError, which ends the job; a backend's
// state() and stop() do not throw.
//
// Enforced (the public methods below, for every backend): arguments are finite before a do_*
// method sees them (std::invalid_argument otherwise); what the backend reports is finite (the
// tip, every joint and the time of state(); the tip and commanded positions of move_by() and
// home()) and its status one MoveStatus names, else the public method throws PluginFault
// (types.hpp), which fails the episode but not the job.
//
// Keys the engine reads by name, where a robot's section declares them (the only ones it reads
// of a robot's section; declare yours under these names and types if the robot has such
// limits): workspace.min_mm and workspace.max_mm ([x, y, z], mm, base frame: the box the tip is
// kept in) and max_move_mm (mm: the longest move_by()). `calfree check` warns when the targets
// box reaches beyond them, and `calfree track` counts the goals it streamed outside the box.
#pragma once

#include <calfree/types.hpp>

#include <string>
#include <vector>

namespace calfree {

class SimScene;

enum class MoveStatus {
  Reached,      // settled at the commanded tip position within tolerance
  Clamped,      // the command left the workspace box and was cut to it; settled there
  Unreachable,  // inverse kinematics found no joint solution (limits, singularity)
  Timeout,      // did not settle within the move timeout
  Collision,    // the arm touched itself or the world; stopped where it was
  Fault         // the device reported a fault or the line to it failed; the arm is stopped
};
const char* to_string(MoveStatus status);

struct MoveResult {
  MoveStatus status = MoveStatus::Reached;
  Vec3 tip_mm = Vec3::Zero();        // tip position actually reached, base frame
  Vec3 commanded_mm = Vec3::Zero();  // tip goal after clamping, base frame
  int ik_iterations = 0;             // simulation only; 0 where unknown
  std::string message;               // human-readable detail for anything but Reached
  bool ok() const { return status == MoveStatus::Reached || status == MoveStatus::Clamped; }
};

struct RobotState {
  Vec3 tip_mm = Vec3::Zero();  // tip position, base frame
  std::vector<double> joints;  // joint positions, rad (prismatic axes: mm)
  bool moving = false;         // still travelling toward a streamed goal
  double time_s = 0;           // robot time: simulated seconds, or seconds since start
  std::string fault;           // empty unless the robot is faulted (then it refuses to move)
};

class Robot {
 public:
  virtual ~Robot() = default;

  // The public methods are the contract the engine relies on: each checks its arguments once,
  // for every backend, calls the backend's protected do_* method and checks what it returns:
  // a backend reporting nonsense (a NaN, a status no enumerator names) throws PluginFault.

  // Current state. Non-blocking. Throws PluginFault when the tip, a joint or the time is not
  // finite.
  RobotState state();

  // Moves the tip by `delta_mm` in the base frame, tool orientation held as at home. Blocks until
  // the arm has settled or the move timed out. A non-finite delta throws std::invalid_argument.
  // Never throws for a move the arm cannot make: the status says why. Throws PluginFault when
  // the backend's result has a non-finite position or an unknown status.
  MoveResult move_by(const Vec3& delta_mm);

  // Streaming goal for real-time tracking: replaces the current goal with the absolute tip
  // position `tip_mm` and returns at once. The arm travels toward the newest goal within its
  // limits while time passes (advance()). Goals outside the workspace are clamped.
  void set_goal(const Vec3& tip_mm);
  void set_goal_by(const Vec3& delta_mm) { set_goal(state().tip_mm + delta_mm); }

  // Lets `dt_s` seconds of robot time pass (simulation: steps the world; hardware: sleeps).
  // A non-finite dt_s throws std::invalid_argument before the backend sees it; dt_s <= 0 lets
  // no time pass (the backend is not called).
  void advance(double dt_s);

  // Moves to the home pose (the start pose of every episode). Blocks and is checked like move_by.
  MoveResult home();

  // Stops all motion at once and drops any streamed goal. Safe to call at any time, any number
  // of times, including on a faulted robot.
  void stop() { do_stop(); }

  // Optional capability: the simulated scene (visual shapes, camera mount, target ball). nullptr
  // on hardware. Vision backends that render or project need it.
  virtual SimScene* scene() { return nullptr; }

 protected:
  // What each backend implements, called only through the public methods above, with their
  // arguments already checked.
  virtual RobotState do_state() = 0;
  virtual MoveResult do_move_by(const Vec3& delta_mm) = 0;
  virtual void do_set_goal(const Vec3& tip_mm) = 0;
  virtual void do_advance(double dt_s) = 0;
  virtual MoveResult do_home() = 0;
  virtual void do_stop() = 0;
};

}  // namespace calfree
