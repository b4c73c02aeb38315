// A serial kinematic chain read from a URDF (urdfdom): rigid bodies joined by revolute joints,
// with their shapes, masses and inertias, and forward kinematics and the Jacobian in Eigen.
//
// URDF links joined by fixed joints are merged into one rigid body, so body 0 is the root link
// with everything fixed to it and body k (k >= 1) is the child link of the k-th revolute joint
// with everything fixed to it. Body frame = the frame of its first URDF link. Units: metres,
// radians, kilograms, as in URDF.
#pragma once

#include <calfree/scene.hpp>
#include <calfree/types.hpp>

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

namespace calfree::bullet_pa10 {

// A URDF this backend cannot use. what() is one line naming the file and the reason.
class ChainError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Primitive {
  VisualShape::Kind kind = VisualShape::Kind::Box;
  Vec3 size = Vec3::Zero();  // m; box: full extents; cylinder: (r, r, length) along z; sphere r
  Pose origin = Pose::Identity();  // in the body frame, m
  Eigen::Vector3f rgb{0.6f, 0.6f, 0.6f};
  std::string role;  // "link", "tool" (fixed after the last joint), "tip_marker" (tip link, or
                     // the sphere added at the tip)
};

struct Body {
  std::vector<std::string> links;  // URDF links merged into this body; links[0] names it
  std::vector<Primitive> visuals;
  std::vector<Primitive> collisions;
  double mass = 0;                                    // kg
  Vec3 com = Vec3::Zero();                            // m, body frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // kg m^2 about com, body axes
};

struct Joint {
  std::string name;
  Pose origin = Pose::Identity();  // child body frame in the parent body frame at q = 0, m
  Vec3 axis = Vec3::UnitZ();       // unit, in the child body frame
  double lower = 0, upper = 0;     // rad; +-infinity for a continuous joint
  double velocity = 0;             // rad/s
  double effort = 0;               // N m
};

// Where the tip lies on the tip link, and the marker drawn there for a tip link without a
// visual of its own (an arm that ends in a bare tool flange).
struct TipMarker {
  Vec3 offset = Vec3::Zero();  // m, in the tip link's frame: the tip is its origin + this
  double radius = 0.012;       // m, of the white sphere added when the tip link has no visual
};

// A URDF link placed on a body.
struct Frame {
  int body = 0;
  Pose in_body = Pose::Identity();
};

class Chain {
 public:
  // Reads and checks a URDF. `source` names it in messages (usually the path). Throws
  // ChainError for anything the backend cannot use: unreadable file, XML error, unsupported
  // joint type or geometry, a branching chain, a missing tip or mount link, a moving link
  // without mass, bad limits. The tip frame is the tip link's frame moved by `marker.offset`;
  // a tip link without a visual gets the marker sphere there (a visual only: it does not
  // collide).
  static Chain from_file(const std::string& path, const std::string& tip_link,
                         const std::string& mount_link, const TipMarker& marker = {});
  static Chain from_string(const std::string& xml, const std::string& source,
                           const std::string& tip_link, const std::string& mount_link,
                           const TipMarker& marker = {});

  const std::string& name() const { return name_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  const std::vector<Body>& bodies() const { return bodies_; }
  const Frame& tip() const { return tip_; }
  const Frame& mount() const { return mount_; }
  // Largest distance from joint k's axis point to any point of the bodies it moves, m: bounds
  // how far anything moves when joint k turns by one radian.
  double reach(int k) const { return reach_[k]; }

  // Poses of every body in the base frame.
  void body_poses(const Eigen::VectorXd& q, std::vector<Pose>& out) const;
  Pose frame_pose(const std::vector<Pose>& bodies, const Frame& f) const {
    return bodies[f.body] * f.in_body;
  }
  Pose tip_pose(const Eigen::VectorXd& q) const;
  // Tip pose and geometric Jacobian: rows 0-2 linear velocity (m/rad), rows 3-5 angular
  // velocity (rad/rad), base frame. `bodies` is scratch space.
  void tip_jacobian(const Eigen::VectorXd& q, std::vector<Pose>& bodies, Pose& tip,
                    Eigen::Matrix<double, 6, Eigen::Dynamic>& J) const;

  // Whether bodies a and b are exempt from self-collision: parent and child, or bodies joined
  // only through joints whose axes meet at one point (a spherical group such as the PA-10's
  // S2-S3 or E1-E2), which touch by design.
  bool collision_exempt(int a, int b) const;

 private:
  std::string name_;
  std::vector<Joint> joints_;
  std::vector<Body> bodies_;
  std::vector<double> reach_;
  std::vector<bool> coincident_;  // coincident_[k]: joint k+1's pivot is joint k's pivot
  Frame tip_, mount_;
};

}  // namespace calfree::bullet_pa10
