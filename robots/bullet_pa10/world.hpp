// The Bullet side of bullet_pa10: the physics world (a btMultiBody built from a Chain, joint
// motors and limits, floor, table, target ball) and a collision checker (the same shapes in a
// btCollisionWorld, posed from joint angles without dynamics). Each object owns its Bullet
// worlds; nothing is global, so separate robots run in separate threads.
#pragma once

#include "chain.hpp"

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace calfree::bullet_pa10 {

struct Box3 {
  Vec3 min = Vec3::Zero();  // m
  Vec3 max = Vec3::Zero();
};

struct WorldOptions {
  double time_step_s = 0.002;
  double gravity_m_s2 = 9.81;
  int solver_iterations = 30;
  double position_gain = 0.2;  // motor kp: fraction of the position error removed per step
  double velocity_gain = 1.0;  // motor kd
  bool table = true;
  Box3 table_box;
  bool self_collision = true;
  bool world_collision = true;
  double margin_m = 0.001;   // collision margin of the convex shapes
  double tolerance_m = 0.0;  // penetration deeper than this counts as a contact
  double target_radius_m = 0.02;
};

// A contact pair: two object ids (body index 0..n, or kFloor / kTable), a < b.
using ContactPair = std::pair<int, int>;
inline constexpr int kFloor = 1000;
inline constexpr int kTable = 1001;
std::string object_name(const Chain& chain, int id);

class CollisionChecker {
 public:
  CollisionChecker(const Chain& chain, const WorldOptions& options);
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;
  // Pairs in contact with the arm posed at q, sorted. A pose where bounding capsules and boxes
  // of the shapes keep every watched pair more than kClearSlack apart has no contact and is
  // answered without asking Bullet.
  const std::vector<ContactPair>& contacts(const Eigen::VectorXd& q);
  // Whether pose q is free of contacts by the gaps found at the last contacts() query, without
  // a new one: for every watched pair, the joints between its two sides cannot close its gap
  // (sum over those joints j of |q_j - q_last_j| * chain.reach(j) stays below it).
  bool proven_free(const Eigen::VectorXd& q) const;
  // Queries answered by Bullet (the rest by the bounds), for benchmarks.
  long bullet_queries() const;
  static constexpr double kClearSlack = 0.002;  // m

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class PhysicsWorld {
 public:
  PhysicsWorld(const Chain& chain, const WorldOptions& options, const Eigen::VectorXd& q0,
               const Vec3& target_m);
  ~PhysicsWorld();
  PhysicsWorld(const PhysicsWorld&) = delete;
  PhysicsWorld& operator=(const PhysicsWorld&) = delete;

  // Joint positions and velocities set directly (no dynamics), motors aimed there.
  void reset(const Eigen::VectorXd& q);
  // Motor targets for the next step.
  void command(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);
  void step();
  void read(Eigen::VectorXd& q, Eigen::VectorXd& qd) const;
  // Pairs in contact after the last step, sorted.
  const std::vector<ContactPair>& contacts();
  void set_target(const Vec3& position_m);
  // Body poses as Bullet has them (its link frames mapped back to the chain's body frames), to
  // check the btMultiBody against the chain's own kinematics.
  std::vector<Pose> body_poses() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace calfree::bullet_pa10
