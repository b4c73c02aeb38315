// Inverse kinematics and joint trajectories for a Chain, in Eigen.
//
// IK: damped least squares on the chain's geometric Jacobian (position, and orientation
// weighted into length units), with damping that rises only near singularities (Nakamura and
// Hanafusa), a secondary task in the null space pulling toward a comfortable posture, and joint
// limits kept by clamping with an active set (a joint that would cross its limit is frozen at
// it and the step is solved again without it).
#pragma once

#include "chain.hpp"

#include <Eigen/Core>
#include <vector>

namespace calfree::bullet_pa10 {

struct IkOptions {
  int max_iterations = 100;
  double tolerance_m = 1e-5;          // position residual that counts as solved
  double tolerance_rad = 1.7e-4;      // orientation residual that counts as solved
  double orientation_weight_m = 0.2;  // metres one radian of orientation error weighs
  double damping_m = 0.01;            // largest damping, reached at a singularity
  double singular_m = 0.03;           // damping starts below this smallest singular value
  double posture_gain = 0.2;          // fraction of the way to the comfort posture per iteration
  double posture_until_m = 5e-4;      // the pull acts only while the (weighted) error exceeds this
  double limit_margin_rad = 0.0175;   // solutions stay this far inside the joint limits
  bool hold_orientation = true;       // false: position only (arms with fewer than 6 joints)
  double max_step_m = 0.05;           // task error handled per iteration, at most
  double max_step_rad = 0.3;
  double max_step_joint_rad = 0.2;  // largest change of any joint per iteration
};

struct IkResult {
  Eigen::VectorXd q;
  bool ok = false;
  int iterations = 0;
  double position_error_m = 0;
  double orientation_error_rad = 0;
};

class Ik {
 public:
  Ik(const Chain& chain, IkOptions options);
  // Solves for the tip at `goal` (position used always, rotation if hold_orientation), from q0.
  IkResult solve(const Eigen::VectorXd& q0, const Pose& goal, const Eigen::VectorXd& comfort);
  const IkOptions& options() const { return opt_; }
  // Lower and upper bounds the solutions keep (limits minus the margin).
  const Eigen::VectorXd& lower() const { return lo_; }
  const Eigen::VectorXd& upper() const { return hi_; }

 private:
  const Chain& chain_;
  IkOptions opt_;
  Eigen::VectorXd lo_, hi_;
  // scratch, reused across calls so a solve does not allocate
  std::vector<Pose> bodies_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6_;
  Eigen::MatrixXd J_, Ja_;
  Eigen::VectorXd e_;
};

// A joint move along a polyline of waypoints (the IK solutions of points on the tip's straight
// line, or just start and end), with a quintic (minimum jerk) time law along it: zero velocity
// and acceleration at both ends. The path parameter grows with `weights`-weighted joint distance
// (a bound on how far any point of the arm moves), so the tip's speed is about even. Duration:
// the shortest whole number of time steps that keeps every joint within speed_fraction of its
// velocity limit and under accel_rad_s2 on every segment.
class JointTrajectory {
 public:
  JointTrajectory() = default;
  JointTrajectory(std::vector<Eigen::VectorXd> waypoints, const Eigen::VectorXd& weights,
                  const Eigen::VectorXd& velocity_limits, double speed_fraction,
                  double accel_rad_s2, double time_step_s);
  int steps() const { return steps_; }
  double duration() const { return steps_ * dt_; }
  // Position and velocity at step k (0 .. steps()).
  void at(int k, Eigen::VectorXd& q, Eigen::VectorXd& qd) const;
  const Eigen::VectorXd& start() const { return pts_.front(); }
  const Eigen::VectorXd& end() const { return pts_.back(); }

 private:
  std::vector<Eigen::VectorXd> pts_;
  std::vector<double> s_;  // path parameter at each waypoint, 0 .. 1
  int steps_ = 0;
  double dt_ = 0;
};

// Angle of the rotation between two orientations, rad.
double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace calfree::bullet_pa10
