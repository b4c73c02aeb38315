// bullet_pa10: a simulated Mitsubishi PA-10 (or any serial URDF arm of revolute joints) in
// Bullet, whose tip moves by commanded displacements in the base frame while the tool holds its
// home orientation, as the paper's servo driver does.
//
// The URDF is read with urdfdom and built into a btMultiBody (revolute joints with limits,
// masses, inertias, collision shapes). move_by() solves damped-least-squares IK (Eigen) at
// waypoints path_step_mm apart on the tip's straight line, each from the last solution; a
// waypoint the arm cannot reach with the tool held is passed as near as it gets, and where that
// fails the goal alone is solved and reached in joint space. The arm then follows a
// quintic-timed joint trajectory through the waypoints within the velocity limits: through
// btMultiBodyJointMotor in `dynamics: full`, by setting the joints directly in
// `dynamics: kinematic` (fast, for pretraining; same results up to the settle tolerance).
// MoveResult::ik_iterations counts every IK iteration of the move. Before a move runs, its joint
// path is checked for collisions (arm against table and floor, and against itself) at steps of
// `collision.step_mm`; a move that would collide stops at the last free pose and reports
// Collision. In full mode the physics contacts are watched as well. Streamed goals (set_goal)
// are followed joint by joint within the velocity and acceleration limits as advance() steps
// the world. World frame = robot base frame; all positions in the interface are mm.
//
// Known limit of the PA-10-7C with the tool held along +x: the wrist point (190 mm behind the
// tip) must stay 359 mm from the shoulder (E1 <= 136 deg), so the corner x < ~530, |y| < ~150,
// z < ~490 mm of the working region x 500..950, y -250..250, z 400..800 (0.6 % of it) is
// unreachable (Unreachable, arm not moved).
//
// Config keys of `robot: {plugin: bullet_pa10, ...}`: the members of BulletPa10Parameters below,
// each key the member's name with `.` for the first `_` of a group (settle.tip_mm is
// settle_tip_mm), its default the member's initializer; their units, ranges and docs are
// BulletPa10Parameters::fields() (bullet_pa10.cpp), from which the schema and docs/config.md come.
#pragma once

#include "chain.hpp"
#include "ik.hpp"

#include <calfree/params.hpp>
#include <calfree/robot.hpp>
#include <calfree/scene.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace calfree::bullet_pa10 {

class CollisionChecker;
class PhysicsWorld;

enum class Dynamics { Full, Kinematic };

struct BulletPa10Parameters {
  // URDF path (relative to the config file) or bundled name: pa10_7c | pa10_6c, found in
  // <prefix>/share/calfree/models
  std::string model = "pa10_7c";
  std::string tip_link = "tip";
  Vec3 tip_offset_mm{0, 0, 0};
  double marker_radius_mm = 12;
  std::string mount_link = "camera_mount";
  // [] = the model's own home (pa10_7c: tip (450, 0, 600) mm, tool along +x; zeros otherwise)
  std::vector<double> home_deg;
  Dynamics dynamics = Dynamics::Full;
  double time_step_s = 0.002;
  double gravity_m_s2 = 9.81;
  int solver_iterations = 30;
  double motor_position_gain = 0.2;
  double motor_velocity_gain = 1.0;
  double speed_fraction = 0.5;
  double accel_rad_s2 = 4;
  double settle_tip_mm = 0.2;
  double settle_speed_mm_s = 2;
  double settle_timeout_s = 2;
  Vec3 workspace_min_mm{400, -350, 330};
  Vec3 workspace_max_mm{1050, 350, 900};
  double path_step_mm = 20;
  double max_move_mm = 600;
  enum class OutOfBox { Clamp, Refuse } out_of_box = OutOfBox::Clamp;
  int ik_max_iterations = 100;
  double ik_tolerance_mm = 0.01;
  double ik_orientation_tolerance_deg = 0.01;
  double ik_orientation_weight_mm = 200;
  double ik_damping_mm = 10;
  double ik_posture_gain = 0.2;
  double ik_limit_margin_deg = 1;
  bool ik_hold_orientation = true;
  bool collision_self = true;
  bool collision_world = true;
  double collision_step_mm = 10;
  double collision_margin_mm = 1;
  double collision_tolerance_mm = 0;
  bool table_enabled = true;
  Vec3 table_min_mm{350, -600, 0};
  Vec3 table_max_mm{1150, 600, 250};
  // the ball where it starts; the engine places it from `targets` and moves it along
  // `track.trajectory`
  Vec3 target_position_mm{700, 0, 600};
  double target_radius_mm = 20;
  static Fields<BulletPa10Parameters> fields();
};

class BulletPa10 final : public Robot, public SimScene {
 public:
  using Parameters = BulletPa10Parameters;
  // The model loads, the boxes' corners are in order, the home posture fits the model and puts
  // the tip in the workspace; builds no world (calfree check). The constructor adds the
  // collision check at home.
  static void validate(const Params& p);
  explicit BulletPa10(const Params& p);
  ~BulletPa10() override;

  RobotState do_state() override;
  void do_advance(double dt_s) override;
  MoveResult do_home() override;
  void do_stop() override;
  SimScene* scene() override { return this; }

  // SimScene
  std::vector<VisualShape> shapes() const override;
  Pose mount_pose() const override;
  Vec3 tip_marker() const override;
  Vec3 target() const override { return target_mm_; }
  double target_radius_mm() const override { return target_radius_mm_; }
  // Places the ball, which stays there until placed again.
  void set_target(const Vec3& position_mm) override;

  // Introspection, for tests, benchmarks and reports.
  const Chain& chain() const { return chain_; }
  Dynamics dynamics() const { return dynamics_; }
  const Eigen::VectorXd& joints() const { return q_; }
  const Eigen::VectorXd& home_joints() const { return q_home_; }
  // Angle between the tool's current orientation and its home orientation, rad.
  double orientation_drift_rad() const;
  // Status of the streamed goal: Reached while travelling or arrived, Unreachable when IK had
  // no exact solution (the arm goes to the nearest it found), Collision when it stopped.
  MoveStatus stream_status() const { return stream_status_; }
  const std::string& stream_message() const { return stream_message_; }

 protected:
  MoveResult do_move_by(const Vec3& delta_mm) override;
  void do_set_goal(const Vec3& tip_mm) override;

 private:
  BulletPa10(const Params& p, const Parameters& c);
  MoveResult move_to(const Vec3& goal_m, MoveStatus ok_status, std::string note);
  // Runs a joint path (waypoints from q_): collision check, then the trajectory.
  MoveResult run_path(std::vector<Eigen::VectorXd> path, const Vec3& goal_m, MoveStatus ok_status,
                      std::string note, int ik_iterations);
  bool step_once();  // one time step of the world with the current commands; false on fault
  Vec3 tip_m(const Eigen::VectorXd& q) const;
  const std::vector<Pose>& bodies_at(const Eigen::VectorXd& q) const;  // cached for the last q
  bool inside_box(const Vec3& p_mm) const;
  Vec3 clamp_box(const Vec3& p_mm) const;
  double sweep_m(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  std::string describe(const std::vector<std::pair<int, int>>& pairs) const;
  MoveResult fault_result() const;
  void stream_step();

  Chain chain_;
  Dynamics dynamics_;
  double dt_;
  IkOptions ik_options_;
  std::unique_ptr<Ik> ik_;
  std::unique_ptr<CollisionChecker> checker_;
  std::unique_ptr<PhysicsWorld> physics_;

  Eigen::VectorXd q_home_, q_, qd_, vmax_;
  Pose tip_home_ = Pose::Identity();
  Eigen::Matrix3d mount_home_rot_ = Eigen::Matrix3d::Identity();
  double speed_fraction_, accel_;
  double settle_tip_m_, settle_speed_m_s_, settle_timeout_s_;
  Vec3 box_min_mm_, box_max_mm_;
  double max_move_mm_;
  bool refuse_;
  double collision_step_m_;
  double path_step_m_;
  bool check_collisions_;

  // streaming
  bool streaming_ = false;
  bool stream_ik_pending_ = false;
  Vec3 stream_goal_m_ = Vec3::Zero(), stream_waypoint_m_ = Vec3::Zero();
  Eigen::VectorXd stream_q_goal_, q_cmd_, v_cmd_, q_free_;
  double stream_sweep_m_ = 0;
  std::vector<std::pair<int, int>> stream_before_;
  MoveStatus stream_status_ = MoveStatus::Reached;
  std::string stream_message_;

  mutable Eigen::VectorXd cache_q_;  // bodies_at's cache: joints, body poses, tip (m)
  mutable std::vector<Pose> cache_bodies_;
  mutable Vec3 cache_tip_ = Vec3::Zero();

  double time_s_ = 0;
  double pending_s_ = 0;  // robot time requested by advance() not yet stepped
  std::string fault_;

  // table and target
  bool table_;
  Vec3 table_min_mm_, table_max_mm_;
  Vec3 target_mm_;
  double target_radius_mm_;
};

}  // namespace calfree::bullet_pa10
