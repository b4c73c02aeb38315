// One reaching episode, as pretraining, evaluation and `calfree reach` run it: home the robot,
// place the target (simulation), let the learner run through an Environment, and turn whatever
// happens (budget spent, robot fault, a plugin throwing or returning garbage) into a result,
// so a failing episode ends that episode, not the process.
#pragma once

#include <calfree/engine/setup.hpp>
#include <calfree/learner.hpp>

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <utility>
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
// learner run (Learner::run), or with `reach_moves` reach from the database alone in at most that
// many moves (its DatabaseReacher, which the learner must have: eval). Never throws for what
// happens inside the episode (placing the ball included), only ConfigError for bad input.
EpisodeRun run_episode(const Setup& setup, Session& session, const Database& db, Rng& rng,
                       const PlaceTarget& place, std::optional<int> reach_moves = std::nullopt);

// The session's learner's DatabaseReacher; ConfigError naming the learner plugin and the fix
// where it has none (`what` names the command that needs it: "eval").
DatabaseReacher& database_reacher(const Setup& setup, Session& session, const std::string& what);

// Draws a target uniformly from the `targets` box that both cameras see from the home pose (the
// ball fully inside both images). Needs a simulated robot; the robot must be at home. Throws
// ConfigError when the box has no such point.
Vec3 sample_target(const Setup& setup, Robot& robot, Rng& rng);

// What keeps the database from reaching every target of the `targets` box in one move: corners
// of the box beyond the robot section's workspace box (workspace.min_mm / max_mm, where the
// plugin has them) or, with the robot's home tip position known, farther from it than
// max_move_mm. One line each; empty when nothing does.
// The robot section's workspace box (workspace.min_mm, workspace.max_mm), where it has one.
std::optional<std::pair<Vec3, Vec3>> workspace_box(const Params& robot);
// Corner k (0..7) of the box [lo, hi]: bit 0 picks x, bit 1 y, bit 2 z from hi.
Vec3 box_corner(const Vec3& lo, const Vec3& hi, int k);

std::vector<std::string> reach_warnings(const Setup& setup, const std::optional<Vec3>& home_tip);

// Whether both cameras of the rig see a ball of radius `radius_mm` at `target` entirely, from
// the mount pose `mount`; ball_in_image: whether `camera` does.
bool target_in_view(const CameraRig& rig, const Pose& mount, const Vec3& target, double radius_mm);
bool ball_in_image(const CameraModel& camera, const Pose& mount, const Vec3& target,
                   double radius_mm);

// Where a point lands in one camera: its pixel, and `where` it is: "in the image", "behind the
// camera" (px then meaningless), "outside, past the left edge".
struct ImagePoint {
  Vec2 px = Vec2::Zero();
  bool in_front = false;
  std::string where;
};
ImagePoint image_point(const CameraModel& camera, const Pose& mount, const Vec3& point_mm);

// `calfree check --session`'s account of the rig at home: where the tip and the targets box's
// corners land in both images, whether the hand-eye condition holds, what share of the box
// (sampled on a grid x grid x grid lattice) both cameras see a ball in (as sample_target draws
// them) and what share one move from the home tip reaches (within robot.max_move_mm and the
// robot's workspace box, where its section has them).
struct RigReport {
  Vec3 tip_mm = Vec3::Zero();      // the tip marker, world
  std::array<ImagePoint, 2> tip;   // camera A, B
  std::array<Vec3, 8> corners_mm;  // the targets box's corners
  std::array<std::array<ImagePoint, 2>, 8> corners;
  bool hand_eye = false;  // both cameras see the tip
  int grid = 7;
  std::array<double, 2> seen_share{};  // share of the box camera A / B sees
  double view_share = 0;               // ... both see
  double reach_share = 0;              // ... one move reaches
  double usable_share = 0;             // ... both see and one move reaches
  std::string reach_limits;            // what limits one move ("" : nothing known)
};
// Needs a simulated robot at home (its scene).
RigReport explain_rig(const Setup& setup, SimScene& scene, const Vec3& home_tip, int grid = 7);

// Parameters for plugin `plugin` in place of the one the config's `section` names: the keys the
// two share (same name and type) are copied, the rest are the plugin's defaults. Pretraining may
// run the projected vision in place of the rendered one; compare runs each method with the
// learner section's shared keys.
Params adapt_params(const Setup& setup, const std::string& section, const PluginInfo& plugin);

}  // namespace calfree::engine
