// One reaching episode, as pretraining, evaluation and `calfree reach` run it: home the robot,
// place the target (simulation), let the learner run through an Environment, and turn whatever
// happens (budget spent, robot fault, a plugin throwing or returning garbage) into a result,
// so a failing episode ends that episode, not the process.
#pragma once

#include <calfree/engine/setup.hpp>
#include <calfree/learner.hpp>

#include <functional>
#include <optional>
#include <vector>

namespace calfree::engine {

struct EpisodeRun {
  EpisodeResult result;
  std::vector<TraceStep> trace;  // the tip locus and J at every observation
  std::optional<Vec3> target;    // where the ball was (simulation)
  bool failed = false;           // stopped by a fault, a budget, or a plugin error
  std::string robot_fault;       // "robot fault: ..." or "device failure: ..." (empty: none)
};

// Where the ball goes once the robot is home (called once, at home): a point (needs a simulated
// robot), or nullopt for wherever it is (hardware: what the cameras see).
using PlaceTarget = std::function<std::optional<Vec3>(Robot&)>;

// A fixed target, or none.
PlaceTarget fixed_target(const std::optional<Vec3>& target);
// A target drawn by sample_target() for each episode where the robot has a scene; none on
// hardware, where the world places the ball.
PlaceTarget drawn_target(const Setup& setup, Rng& rng);

// Runs one episode with `session`'s learner: homes the robot once, places the ball, lets the
// learner run. Never throws for what happens inside the episode (placing the ball included),
// only ConfigError for bad input.
EpisodeRun run_episode(const Setup& setup, Session& session, const Database& db, Rng& rng,
                       const PlaceTarget& place);

// Draws a target uniformly from the `targets` box that both cameras see from the home pose (the
// ball fully inside both images). Needs a simulated robot; the robot must be at home. Throws
// ConfigError when the box has no such point.
Vec3 sample_target(const Setup& setup, Robot& robot, Rng& rng);

// What is wrong with an observation a vision plugin returned: a marker reported visible at a
// pixel position that is not finite or outside its image ("" when nothing is). Such numbers
// would turn into keys and J.
std::string implausible_marker(const Observation& obs, const CameraRig& rig);

// What keeps the database from reaching every target of the `targets` box in one move: corners
// of the box beyond the robot section's workspace box (workspace.min_mm / max_mm, where the
// plugin has them) or, with the robot's home tip position known, farther from it than
// max_move_mm. One line each; empty when nothing does.
std::vector<std::string> reach_warnings(const Setup& setup, const std::optional<Vec3>& home_tip);

// Whether both cameras of the rig see a ball of radius `radius_mm` at `target` entirely, from
// the mount pose `mount`.
bool target_in_view(const CameraRig& rig, const Pose& mount, const Vec3& target, double radius_mm);

// Parameters for plugin `plugin` in place of the one the config's `section` names: the keys the
// two share (same name and type) are copied, the rest are the plugin's defaults. Evaluation
// runs database_only with the search window and stop_J of whatever learner the config names;
// pretraining may run the projected vision in place of the rendered one.
Params adapt_params(const Setup& setup, const std::string& section, const PluginInfo& plugin);

}  // namespace calfree::engine
