// SimScene: the optional capability of simulated robots that vision backends render or project,
// and that pretraining and tracking use to place and move the target ball.
// All positions in mm, in the robot base frame (which is the world frame of the simulation).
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
