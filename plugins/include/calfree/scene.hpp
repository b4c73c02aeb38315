// SimScene: the optional capability of simulated robots that vision backends render or project,
// and that pretraining and tracking use to place and move the target ball. A robot offers it by
// returning itself (or a member) from Robot::scene(); hardware returns nullptr.
// All positions in mm, in the robot base frame (which is the world frame of the simulation).
//
// The contract a scene keeps for the simulated cameras (`projected`, `rendered`; guide section
// "Simulated scene"; share/calfree/example_scene keeps it in one file):
// - Markers: one Sphere of role "tip_marker" centred on tip_marker() and one Sphere of role
//   "target" centred on target() with radius target_radius_mm() (the first shape of a role
//   counts). `projected` takes the centres from those methods and the tip marker's radius from
//   its shape; `rendered` draws every shape and finds the markers by colour (detector defaults:
//   the tip marker white, the target red), so no other shape may be white or red. The other
//   roles ("link", "tool", "table", "floor", any name) only hide markers, and name what hides
//   them in messages ("hidden behind the tool").
// - The mount frame: mount_pose() is the frame the cameras ride on (the config's `cameras`
//   positions are in it). Its origin is the tip marker's centre and, at home, its axes are the
//   base frame's; it moves rigidly with the tool. The engine refuses a rig whose cameras do not
//   both see the tip (the hand-eye condition).
// - The target box: from home, both cameras must see points of the config's `targets` box;
//   pretraining draws each episode's target from the part in view (`calfree check --session`
//   says how much that is) and fails when there is none.
// - Calls: from the thread that runs the robot, between its moves, never concurrently with it.
//   shapes() is asked at every observation, so keep it cheap; none of the methods blocks or
//   throws. set_target() is kinematic: the engine places the ball after home() for each episode
//   and moves it every control cycle of `calfree track`.
#pragma once

#include <calfree/types.hpp>

#include <string>
#include <vector>

namespace calfree {

struct VisualShape {
  enum class Kind { Box, Cylinder, Sphere };
  Kind kind = Kind::Box;
  Vec3 size = Vec3::Zero();      // Box: full extents x, y, z; Cylinder: radius, radius, length
                                 // (along local z); Sphere: radius, radius, radius. mm
  Pose pose = Pose::Identity();  // shape centre in the world, mm
  Eigen::Vector3f rgb{0.6f, 0.6f, 0.6f};  // colour, 0..1
  std::string role;  // "link", "tool", "tip_marker", "target", "table", "floor"
};

class SimScene {
 public:
  virtual ~SimScene() = default;
  // Every visual shape with its current pose.
  virtual std::vector<VisualShape> shapes() const = 0;
  // Pose of the camera mount frame in the world (camera mounts are given relative to it).
  virtual Pose mount_pose() const = 0;
  // Centre of the white tip marker, world.
  virtual Vec3 tip_marker() const = 0;
  // Centre and radius of the red target ball, world.
  virtual Vec3 target() const = 0;
  virtual double target_radius_mm() const = 0;
  // Places the ball (kinematic: it stays where it is put).
  virtual void set_target(const Vec3& position_mm) = 0;
};

}  // namespace calfree
