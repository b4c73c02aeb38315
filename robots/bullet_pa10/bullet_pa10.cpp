#include "bullet_pa10.hpp"

#include "world.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

#ifndef CALFREE_MODELS_REL
#define CALFREE_MODELS_REL "../../../share/calfree/models"
#endif

namespace calfree::bullet_pa10 {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Home postures of the bundled models: the tip marker at (450, 0, 600) mm with the tool axis
// along +x, elbow up, arm in the x-z plane (planar inverse kinematics of the URDF's lengths).
const std::map<std::string, std::vector<double>>& bundled_homes() {
  static const std::map<std::string, std::vector<double>> homes = {
      {"pa10_7c", {0, -30.6586, 0, 132.4412, 0, -11.7826, 0}},
      {"pa10_6c", {0, -25.5323, 130.3866, 0, -14.8544, 0}},
  };
  return homes;
}

std::string mm_text(const Vec3& v) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  os << "(" << v.x() << ", " << v.y() << ", " << v.z() << ") mm";
  return os.str();
}

// Folders that may hold the bundled models, found from this code's own file (the plugin, or a
// program it is linked into): the install layout's share folder relative to the plugin folder,
// and ../share for programs in bin/.
std::vector<std::filesystem::path> model_dirs() {
  std::vector<std::filesystem::path> out;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&model_dirs), &info) && info.dli_fname) {
    const auto dir = std::filesystem::absolute(info.dli_fname).parent_path();
    out.push_back((dir / CALFREE_MODELS_REL).lexically_normal());
    out.push_back((dir / "../share/calfree/models").lexically_normal());
  }
  return out;
}

std::string resolve_model(const Params& p, const BulletPa10Parameters& c) {
  const std::string& m = c.model;
  if (m.empty()) p.fail("model", "is empty; give a URDF path or one of pa10_7c, pa10_6c");
  const bool is_path = m.find('/') != std::string::npos ||
                       (m.size() > 5 && m.compare(m.size() - 5, 5, ".urdf") == 0);
  if (is_path) return p.path("model");
  std::string tried;
  for (const auto& dir : model_dirs()) {
    const auto file = dir / (m + ".urdf");
    std::error_code ec;
    if (std::filesystem::is_regular_file(file, ec)) return file.string();
    tried += (tried.empty() ? "" : ", ") + file.string();
  }
  p.fail("model", "no bundled model '" + m + "' (tried " + (tried.empty() ? "nothing" : tried) +
                      "); give a URDF path (relative to the config file) or one of pa10_7c, "
                      "pa10_6c");
}

Chain load_chain(const Params& p, const BulletPa10Parameters& c) {
  const std::string file = resolve_model(p, c);
  try {
    return Chain::from_file(file, c.tip_link, c.mount_link,
                            {c.tip_offset_mm / 1000, c.marker_radius_mm / 1000});
  } catch (const ChainError& e) {
    p.fail("model", e.what());
  }
}

bool in_box(const Vec3& v, const Vec3& lo, const Vec3& hi) {
  return (v.array() >= lo.array()).all() && (v.array() <= hi.array()).all();
}

// The home posture (rad) of `home_deg`, or the model's bundled one: one angle per joint, each
// within its limits, the tip inside the workspace box, whose corners (and the table's) are in
// order. What needs the collision world (the arm free at home) is the constructor's.
Eigen::VectorXd home_posture(const Params& p, const BulletPa10Parameters& c, const Chain& chain) {
  const Vec3 &box_min = c.workspace_min_mm, &box_max = c.workspace_max_mm;
  if ((box_min.array() >= box_max.array()).any())
    p.fail("workspace.max_mm", "must be above workspace.min_mm on every axis");
  if (c.table_enabled && (c.table_min_mm.array() >= c.table_max_mm.array()).any())
    p.fail("table.max_mm", "must be above table.min_mm on every axis");
  const int n = chain.dof();
  std::vector<double> home_deg = c.home_deg;
  if (home_deg.empty()) {
    auto it = bundled_homes().find(chain.name());
    home_deg = it != bundled_homes().end() && static_cast<int>(it->second.size()) == n
                   ? it->second
                   : std::vector<double>(n, 0.0);
  }
  if (static_cast<int>(home_deg.size()) != n) {
    std::string names;
    for (const auto& j : chain.joints()) names += (names.empty() ? "" : ", ") + j.name;
    p.fail("home_deg", "has " + std::to_string(home_deg.size()) + " values; the model has " +
                           std::to_string(n) + " joints (" + names + ")");
  }
  Eigen::VectorXd q(n);
  for (int j = 0; j < n; ++j) {
    q[j] = home_deg[j] * kDeg;
    const auto& jt = chain.joints()[j];
    if (q[j] < jt.lower || q[j] > jt.upper) {
      std::ostringstream os;
      os << "joint " << jt.name << " = " << home_deg[j] << " deg lies outside its limits ["
         << jt.lower / kDeg << ", " << jt.upper / kDeg << "] deg";
      p.fail("home_deg", os.str());
    }
  }
  const Vec3 home_mm = chain.tip_pose(q).translation() * 1000;
  if (!in_box(home_mm, box_min, box_max))
    p.fail("home_deg", "puts the tip at " + mm_text(home_mm) + ", outside the workspace box");
  return q;
}

Pose scaled(const Pose& p_m) {
  Pose out = p_m;
  out.translation() *= 1000.0;
  return out;
}

bool has_new(const std::vector<ContactPair>& now, const std::vector<ContactPair>& before,
             ContactPair* first) {
  for (const auto& c : now)
    if (!std::binary_search(before.begin(), before.end(), c)) {
      if (first) *first = c;
      return true;
    }
  return false;
}

}  // namespace

Fields<BulletPa10Parameters> BulletPa10Parameters::fields() {
  using P = BulletPa10Parameters;
  using namespace param;
  return {
      field("model", &P::model, "",
            "URDF file (relative to this config file) or bundled model: pa10_7c, pa10_6c"),
      field("tip_link", &P::tip_link, "",
            "URDF link that carries the tip (the centre of the white marker): its origin + "
            "tip_offset_mm"),
      field("tip_offset_mm", &P::tip_offset_mm, "mm",
            "the tip in tip_link's frame (e.g. a tool's length along a bare flange's axis)"),
      field("marker.radius_mm", &P::marker_radius_mm, "mm",
            "radius of the white marker sphere added at the tip when tip_link has no visual "
            "(one that has is the marker itself)",
            1, 500),
      field("mount_link", &P::mount_link, "",
            "URDF link whose origin is the camera mount frame's origin"),
      field("home_deg", &P::home_deg, "deg",
            "joint angles at home; [] = the model's own (pa10_7c, pa10_6c: tip at "
            "(450, 0, 600) mm, tool along +x; zeros for other URDFs)"),
      one_of("dynamics", &P::dynamics,
             {{"full", Dynamics::Full}, {"kinematic", Dynamics::Kinematic}},
             "full: joint motors through Bullet's dynamics; kinematic: joints set directly (fast)"),
      field("time_step_s", &P::time_step_s, "s", "fixed simulation time step", 1e-4, 0.05),
      field("gravity_m_s2", &P::gravity_m_s2, "m/s^2", "gravity along -z", 0, 100),
      field("solver_iterations", &P::solver_iterations, "",
            "Bullet constraint solver iterations per step", 1, 1000),
      field("motor.position_gain", &P::motor_position_gain, "",
            "joint motor kp: fraction of the position error corrected per step", 0, 1),
      field("motor.velocity_gain", &P::motor_velocity_gain, "",
            "joint motor kd: weight of the velocity error", 0, 10),
      field("speed_fraction", &P::speed_fraction, "",
            "fraction of each joint's velocity limit that trajectories use", 0.01, 1),
      field("accel_rad_s2", &P::accel_rad_s2, "rad/s^2", "joint acceleration bound of trajectories",
            0.01, 1000),
      field("settle.tip_mm", &P::settle_tip_mm, "mm",
            "a move has settled when the tip is this close to its "
            "goal",
            1e-4, 100),
      field("settle.speed_mm_s", &P::settle_speed_mm_s, "mm/s", "... and moves slower than this",
            1e-4, 1e4),
      field("settle.timeout_s", &P::settle_timeout_s, "s",
            "robot time allowed after a trajectory ends to settle; then the move times out", 0,
            1000),
      field("workspace.min_mm", &P::workspace_min_mm, "mm",
            "lower corner of the box the tip stays in"),
      field("workspace.max_mm", &P::workspace_max_mm, "mm",
            "upper corner of the box the tip stays in"),
      field("path_step_mm", &P::path_step_mm, "mm",
            "moves follow the tip's straight line through IK waypoints this far apart", 0.1, 1e4),
      field("max_move_mm", &P::max_move_mm, "mm",
            "largest single move_by (600: every point of the default target box from home)", 1e-3),
      one_of("out_of_box", &P::out_of_box,
             {{"clamp", P::OutOfBox::Clamp}, {"refuse", P::OutOfBox::Refuse}},
             "a move leaving the box or longer than max_move_mm: clamp (cut to it, status "
             "clamped) or refuse (not made, status unreachable)"),
      field("ik.max_iterations", &P::ik_max_iterations, "",
            "inverse kinematics iterations before a goal counts as unreachable", 1, 100000),
      field("ik.tolerance_mm", &P::ik_tolerance_mm, "mm",
            "IK position residual that counts as solved", 1e-6, 10),
      field("ik.orientation_tolerance_deg", &P::ik_orientation_tolerance_deg, "deg",
            "IK orientation residual that counts as solved", 1e-6, 10),
      field("ik.orientation_weight_mm", &P::ik_orientation_weight_mm, "mm",
            "length that one radian of orientation error weighs in IK", 1e-3, 1e5),
      field("ik.damping_mm", &P::ik_damping_mm, "mm",
            "largest damped-least-squares damping, reached at a singularity (it grows as the "
            "smallest singular value falls below 3x this)",
            0, 1e4),
      field("ik.posture_gain", &P::ik_posture_gain, "",
            "null-space pull toward the home posture, fraction per IK iteration", 0, 1),
      field("ik.limit_margin_deg", &P::ik_limit_margin_deg, "deg",
            "IK solutions stay this far inside the joint limits", 0, 90),
      field("ik.hold_orientation", &P::ik_hold_orientation, "",
            "hold the tool's home orientation (false: position only, for arms with fewer than 6 "
            "joints)"),
      field("collision.self", &P::collision_self, "",
            "detect collisions of the arm with itself (non-adjacent links)"),
      field("collision.world", &P::collision_world, "",
            "detect collisions of the arm with the table and the floor"),
      field("collision.step_mm", &P::collision_step_mm, "mm",
            "largest motion of any point of the arm between collision checks along a path", 0.1,
            1000),
      field("collision.margin_mm", &P::collision_margin_mm, "mm",
            "Bullet collision margin of the convex shapes (inside their outer size)", 0, 50),
      field("collision.tolerance_mm", &P::collision_tolerance_mm, "mm",
            "penetration deeper than this counts as a collision", 0, 100),
      field("table.enabled", &P::table_enabled, "",
            "put a table (a solid box) under the working region"),
      field("table.min_mm", &P::table_min_mm, "mm", "lower corner of the table"),
      field("table.max_mm", &P::table_max_mm, "mm", "upper corner of the table (z: its top)"),
      field("target.position_mm", &P::target_position_mm, "mm",
            "initial centre of the red target ball"),
      field("target.radius_mm", &P::target_radius_mm, "mm", "radius of the target ball", 1, 500),
  };
}

void BulletPa10::validate(const Params& p) {
  const auto c = load<Parameters>(p);
  home_posture(p, c, load_chain(p, c));
}

BulletPa10::BulletPa10(const Params& p) : BulletPa10(p, load<Parameters>(p)) {}

BulletPa10::BulletPa10(const Params& p, const Parameters& c)
    : chain_(load_chain(p, c)),
      dynamics_(c.dynamics),
      dt_(c.time_step_s),
      speed_fraction_(c.speed_fraction),
      accel_(c.accel_rad_s2),
      settle_tip_m_(c.settle_tip_mm / 1000),
      settle_speed_m_s_(c.settle_speed_mm_s / 1000),
      settle_timeout_s_(c.settle_timeout_s),
      box_min_mm_(c.workspace_min_mm),
      box_max_mm_(c.workspace_max_mm),
      max_move_mm_(c.max_move_mm),
      refuse_(c.out_of_box == Parameters::OutOfBox::Refuse),
      collision_step_m_(c.collision_step_mm / 1000),
      path_step_m_(c.path_step_mm / 1000),
      check_collisions_(c.collision_self || c.collision_world),
      table_(c.table_enabled),
      table_min_mm_(c.table_min_mm),
      table_max_mm_(c.table_max_mm),
      target_mm_(c.target_position_mm),
      target_radius_mm_(c.target_radius_mm) {
  const int n = chain_.dof();
  ik_options_.max_iterations = c.ik_max_iterations;
  ik_options_.tolerance_m = c.ik_tolerance_mm / 1000;
  ik_options_.tolerance_rad = c.ik_orientation_tolerance_deg * kDeg;
  ik_options_.orientation_weight_m = c.ik_orientation_weight_mm / 1000;
  ik_options_.damping_m = c.ik_damping_mm / 1000;
  ik_options_.singular_m = 3 * ik_options_.damping_m;
  ik_options_.posture_gain = c.ik_posture_gain;
  ik_options_.limit_margin_rad = c.ik_limit_margin_deg * kDeg;
  ik_options_.hold_orientation = c.ik_hold_orientation;
  ik_ = std::make_unique<Ik>(chain_, ik_options_);

  vmax_.resize(n);
  for (int j = 0; j < n; ++j) vmax_[j] = chain_.joints()[j].velocity;

  q_home_ = home_posture(p, c, chain_);
  tip_home_ = chain_.tip_pose(q_home_);
  {
    std::vector<Pose> bodies;
    chain_.body_poses(q_home_, bodies);
    mount_home_rot_ = chain_.frame_pose(bodies, chain_.mount()).linear();
  }

  WorldOptions wo;
  wo.time_step_s = dt_;
  wo.gravity_m_s2 = c.gravity_m_s2;
  wo.solver_iterations = c.solver_iterations;
  wo.position_gain = c.motor_position_gain;
  wo.velocity_gain = c.motor_velocity_gain;
  wo.table = table_;
  wo.table_box = {table_min_mm_ / 1000, table_max_mm_ / 1000};
  wo.self_collision = c.collision_self;
  wo.world_collision = c.collision_world;
  wo.margin_m = c.collision_margin_mm / 1000;
  wo.tolerance_m = c.collision_tolerance_mm / 1000;
  wo.target_radius_m = target_radius_mm_ / 1000;
  checker_ = std::make_unique<CollisionChecker>(chain_, wo);
  if (check_collisions_) {
    const auto& c = checker_->contacts(q_home_);
    if (!c.empty()) p.fail("home_deg", "the arm collides at home: " + describe(c));
  }
  if (dynamics_ == Dynamics::Full)
    physics_ = std::make_unique<PhysicsWorld>(chain_, wo, q_home_, target_mm_ / 1000);

  q_ = q_cmd_ = q_free_ = q_home_;
  qd_ = v_cmd_ = Eigen::VectorXd::Zero(n);
}

BulletPa10::~BulletPa10() = default;

// ---------------------------------------------------------------------------------------------
// helpers

// state(), every move and each observation's scene queries (shapes, mount pose, tip marker) ask
// for the body poses of the same joints again and again: the last answer is kept (same joints,
// same value).
const std::vector<Pose>& BulletPa10::bodies_at(const Eigen::VectorXd& q) const {
  if (q.size() != cache_q_.size() || q != cache_q_) {
    chain_.body_poses(q, cache_bodies_);
    cache_tip_ = chain_.frame_pose(cache_bodies_, chain_.tip()).translation();
    cache_q_ = q;
  }
  return cache_bodies_;
}

Vec3 BulletPa10::tip_m(const Eigen::VectorXd& q) const {
  bodies_at(q);
  return cache_tip_;
}

bool BulletPa10::inside_box(const Vec3& p) const { return in_box(p, box_min_mm_, box_max_mm_); }

Vec3 BulletPa10::clamp_box(const Vec3& p) const {
  return p.cwiseMax(box_min_mm_).cwiseMin(box_max_mm_);
}

double BulletPa10::sweep_m(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  double s = 0;
  for (int j = 0; j < a.size(); ++j) s += std::abs(b[j] - a[j]) * chain_.reach(j);
  return s;
}

std::string BulletPa10::describe(const std::vector<std::pair<int, int>>& pairs) const {
  std::string out;
  for (const auto& [a, b] : pairs) {
    if (!out.empty()) out += "; ";
    out += object_name(chain_, a) + " with " + object_name(chain_, b);
  }
  return out;
}

MoveResult BulletPa10::fault_result() const {
  MoveResult r;
  r.status = MoveStatus::Fault;
  r.tip_mm = tip_m(q_) * 1000;
  r.commanded_mm = r.tip_mm;
  r.message = fault_;
  return r;
}

double BulletPa10::orientation_drift_rad() const {
  return rotation_angle(chain_.tip_pose(q_).linear(), tip_home_.linear());
}

bool BulletPa10::step_once() {
  if (physics_) {
    physics_->command(q_cmd_, v_cmd_);
    physics_->step();
    physics_->read(q_, qd_);
    if (!q_.allFinite() || !qd_.allFinite()) {
      fault_ = "the simulation diverged (non-finite joint state); build a new robot";
      return false;
    }
  } else {
    q_ = q_cmd_;
    qd_ = v_cmd_;
  }
  time_s_ += dt_;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Robot

RobotState BulletPa10::do_state() {
  RobotState s;
  s.tip_mm = tip_m(q_) * 1000;
  s.joints.assign(q_.data(), q_.data() + q_.size());
  s.moving = streaming_ || qd_.cwiseAbs().maxCoeff() > 1e-4;
  s.time_s = time_s_;
  s.fault = fault_;
  return s;
}

MoveResult BulletPa10::do_move_by(const Vec3& delta_mm) {
  if (!fault_.empty()) return fault_result();
  streaming_ = false;
  const Vec3 tip_mm = tip_m(q_) * 1000;
  Vec3 delta = delta_mm;
  std::string note;
  bool clamped = false;
  const double len = delta.norm();
  if (len > max_move_mm_) {
    std::ostringstream os;
    os << "move of " << len << " mm exceeds max_move_mm (" << max_move_mm_ << " mm)";
    if (refuse_) {
      MoveResult r;
      r.status = MoveStatus::Unreachable;
      r.tip_mm = r.commanded_mm = tip_mm;
      r.message = "refused: " + os.str() + "; not moved";
      return r;
    }
    delta *= max_move_mm_ / len;
    clamped = true;
    note = os.str() + "; shortened to it";
  }
  const Vec3 wanted = tip_mm + delta;
  const Vec3 goal = clamp_box(wanted);
  if ((goal - wanted).norm() > 1e-9) {
    if (refuse_) {
      MoveResult r;
      r.status = MoveStatus::Unreachable;
      r.tip_mm = r.commanded_mm = tip_mm;
      r.message = "refused: goal " + mm_text(wanted) + " leaves the workspace box; not moved";
      return r;
    }
    clamped = true;
    note += (note.empty() ? "" : "; ") + std::string("goal ") + mm_text(wanted) +
            " left the workspace box; clamped to " + mm_text(goal);
  }
  return move_to(goal / 1000, clamped ? MoveStatus::Clamped : MoveStatus::Reached, note);
}

MoveResult BulletPa10::move_to(const Vec3& goal_m, MoveStatus ok_status, std::string note) {
  Pose goal = Pose::Identity();
  goal.linear() = tip_home_.linear();
  goal.translation() = goal_m;
  // IK at points along the tip's straight line, each from the last solution: the tip follows
  // the line with the tool held (the arm moves between waypoints in joint space, path_step_mm
  // apart), and each solve is a small step, which keeps DLS far from its local minima.
  const Vec3 start = tip_m(q_);
  const int n = std::max(1, static_cast<int>(std::ceil((goal_m - start).norm() / path_step_m_)));
  std::vector<Eigen::VectorXd> path{q_};
  int iterations = 0;
  IkResult ik;
  for (int i = 1; i <= n; ++i) {
    Pose wp = goal;
    wp.translation() = start + (goal_m - start) * (static_cast<double>(i) / n);
    ik = ik_->solve(path.back(), wp, q_home_);
    iterations += ik.iterations;
    // A waypoint out of reach (the line crosses a corner the arm cannot hold the tool in) is
    // passed as near as the arm gets: the path hugs the edge of the reachable space and stays
    // on the arm's current branch. Only the goal itself must be solved exactly.
    // A chain that falls a whole step behind the line has left the reach for good.
    if (!ik.ok && (i == n || ik.position_error_m > path_step_m_)) break;
    path.push_back(ik.q);
  }
  if (!ik.ok) {
    // The line leaves the arm's reach on the way (or the DLS stalled): the goal alone, solved
    // from here and then from home, is reached in joint space if it is reachable at all.
    path.resize(1);
    for (const Eigen::VectorXd* from : {&q_, &q_home_}) {
      ik = ik_->solve(*from, goal, q_home_);
      iterations += ik.iterations;
      if (ik.ok) break;
    }
    if (!ik.ok) {
      MoveResult r;
      r.status = MoveStatus::Unreachable;
      r.tip_mm = tip_m(q_) * 1000;
      r.commanded_mm = goal_m * 1000;
      r.ik_iterations = iterations;
      std::ostringstream os;
      os << "no joint solution for " << mm_text(goal_m * 1000);
      if (ik_options_.hold_orientation)
        os << " with the tool orientation held (best: " << ik.position_error_m * 1000 << " mm, "
           << ik.orientation_error_rad / kDeg << " deg off";
      else
        os << " (best: " << ik.position_error_m * 1000 << " mm off";
      os << "; out of reach, joint limits or a singularity); not moved";
      r.message = os.str();
      return r;
    }
    path.push_back(ik.q);
  }
  return run_path(std::move(path), goal_m, ok_status, std::move(note), iterations);
}

MoveResult BulletPa10::run_path(std::vector<Eigen::VectorXd> path, const Vec3& goal_m,
                                MoveStatus ok_status, std::string note, int ik_iterations) {
  MoveResult r;
  r.commanded_mm = goal_m * 1000;
  r.ik_iterations = ik_iterations;

  // Check the joint path for collisions before moving, at steps of collision.step_mm of the
  // fastest point of the arm; a path that would collide ends at the last free pose.
  // Samples the checker proves free from the gaps at the last checked pose skip the query:
  // they have no contact at all, so the outcome is the same with far fewer queries.
  std::string hit;
  if (check_collisions_) {
    const std::vector<ContactPair> before = checker_->contacts(path.front());
    std::vector<Eigen::VectorXd> free{path.front()};
    for (std::size_t i = 1; i < path.size() && hit.empty(); ++i) {
      const Eigen::VectorXd& a = path[i - 1];
      const Eigen::VectorXd& b = path[i];
      const int samples =
          std::max(1, static_cast<int>(std::ceil(sweep_m(a, b) / collision_step_m_)));
      for (int k = 1; k <= samples; ++k) {
        const Eigen::VectorXd x = a + (b - a) * (static_cast<double>(k) / samples);
        if (checker_->proven_free(x)) continue;
        ContactPair first;
        if (has_new(checker_->contacts(x), before, &first)) {
          if (k > 1) free.push_back(a + (b - a) * (static_cast<double>(k - 1) / samples));
          hit = describe({first});
          break;
        }
      }
      if (hit.empty()) free.push_back(b);
    }
    path = std::move(free);
  }
  Eigen::VectorXd weights(chain_.dof());
  for (int j = 0; j < chain_.dof(); ++j) weights[j] = chain_.reach(j);
  const JointTrajectory traj(std::move(path), weights, vmax_, speed_fraction_, accel_, dt_);
  const Eigen::VectorXd& q_end = traj.end();
  bool stopped = false;
  if (dynamics_ == Dynamics::Kinematic) {
    q_ = q_cmd_ = q_end;
    qd_ = v_cmd_ = Eigen::VectorXd::Zero(q_.size());
    time_s_ += traj.duration();
  } else {
    const std::vector<ContactPair> before = physics_->contacts();
    for (int k = 1; k <= traj.steps(); ++k) {
      traj.at(k, q_cmd_, v_cmd_);
      if (!step_once()) return fault_result();
      ContactPair first;
      if (check_collisions_ && has_new(physics_->contacts(), before, &first)) {
        // touched something the path check did not foresee: hold where the arm is
        q_cmd_ = q_;
        v_cmd_.setZero();
        hit = describe({first});
        stopped = true;
        break;
      }
    }
    if (!stopped) {
      q_cmd_ = q_end;
      v_cmd_.setZero();
      const Vec3 settle_goal = hit.empty() ? goal_m : tip_m(q_end);
      const int max_steps = static_cast<int>(std::ceil(settle_timeout_s_ / dt_));
      bool settled = false;
      std::vector<Pose> bodies;
      Pose tip;
      Eigen::Matrix<double, 6, Eigen::Dynamic> J;
      for (int k = 0;; ++k) {
        chain_.tip_jacobian(q_, bodies, tip, J);
        const double err = (tip.translation() - settle_goal).norm();
        const double speed = (J.topRows<3>() * qd_).norm();
        if (err < settle_tip_m_ && speed < settle_speed_m_s_) {
          settled = true;
          break;
        }
        if (k >= max_steps) break;
        if (!step_once()) return fault_result();
      }
      if (!settled && hit.empty()) {
        const Vec3 tip_now = tip_m(q_);
        std::ostringstream os;
        os << "did not settle within " << settle_timeout_s_ << " s after the trajectory: tip "
           << (tip_now - goal_m).norm() * 1000 << " mm from the goal";
        r.status = MoveStatus::Timeout;
        r.message = os.str();
      }
    }
  }
  r.tip_mm = tip_m(q_) * 1000;
  q_free_ = q_cmd_;
  if (!hit.empty()) {
    r.status = MoveStatus::Collision;
    r.message = "collision: " + hit + "; stopped at " + mm_text(r.tip_mm);
  } else if (r.status != MoveStatus::Timeout) {
    r.status = ok_status;
    r.message = std::move(note);
  }
  return r;
}

MoveResult BulletPa10::do_home() {
  if (!fault_.empty()) return fault_result();
  streaming_ = false;
  return run_path({q_, q_home_}, tip_home_.translation(), MoveStatus::Reached, "", 0);
}

void BulletPa10::do_stop() {
  streaming_ = false;
  stream_ik_pending_ = false;
  q_cmd_ = q_;
  v_cmd_ = Eigen::VectorXd::Zero(q_.size());
  if (!physics_) qd_ = v_cmd_;  // kinematic: stops at once; full: the motors brake
}

void BulletPa10::do_set_goal(const Vec3& tip_mm) {
  if (!fault_.empty()) return;
  stream_goal_m_ = clamp_box(tip_mm) / 1000;
  if (!streaming_) {
    // start from where the arm is, at rest in the command
    q_cmd_ = q_;
    q_free_ = q_;
    v_cmd_.setZero(q_.size());
    stream_sweep_m_ = 0;
    stream_q_goal_ = q_;
    // contacts present when streaming starts do not count (the arm may back out of them)
    stream_before_ = check_collisions_ ? checker_->contacts(q_) : std::vector<ContactPair>{};
  }
  streaming_ = true;
  stream_ik_pending_ = true;
  stream_status_ = MoveStatus::Reached;
  stream_message_.clear();
}

void BulletPa10::stream_step() {
  if (!streaming_) return;
  // As move_by, the tip follows the straight line to the goal, through IK waypoints: the
  // joints head for a waypoint up to two path steps ahead of the commanded tip, and the next one
  // is solved once they are within a step of it, so they never slow down on the way. A goal far
  // away reached in joint space alone swung the tip up to 250 mm off the line
  // (BulletPa10.FarStreamedGoalIsReachedAlongTheTipsStraightLine), and the cameras lost the ball.
  const Vec3 tip_cmd = tip_m(q_cmd_);
  const bool last = (stream_waypoint_m_ == stream_goal_m_);
  if (!stream_ik_pending_ && !last && (stream_waypoint_m_ - tip_cmd).norm() < path_step_m_)
    stream_ik_pending_ = true;
  if (stream_ik_pending_) {
    const Vec3 to_goal = stream_goal_m_ - tip_cmd;
    const double ahead = 2 * path_step_m_;
    stream_waypoint_m_ =
        to_goal.norm() > ahead ? Vec3(tip_cmd + to_goal.normalized() * ahead) : stream_goal_m_;
    Pose goal = Pose::Identity();
    goal.linear() = tip_home_.linear();
    goal.translation() = stream_waypoint_m_;
    // warm start from the last solution: consecutive waypoints are close
    IkResult ik = ik_->solve(stream_q_goal_, goal, q_home_);
    if (!ik.ok && !(stream_waypoint_m_ == stream_goal_m_)) {
      // the line leaves the arm's reach: as move_by, the goal itself in joint space
      stream_waypoint_m_ = stream_goal_m_;
      goal.translation() = stream_goal_m_;
      ik = ik_->solve(stream_q_goal_, goal, q_home_);
    }
    stream_q_goal_ = ik.q;
    stream_ik_pending_ = false;
    if (!ik.ok) {
      stream_status_ = MoveStatus::Unreachable;
      std::ostringstream os;
      os << "no exact joint solution for " << mm_text(stream_goal_m_ * 1000) << " (off by "
         << ik.position_error_m * 1000 << " mm); going to the nearest";
      stream_message_ = os.str();
    }
  }
  const int n = static_cast<int>(q_cmd_.size());
  const Eigen::VectorXd q_prev = q_cmd_;
  bool arrived = true;
  // every joint covers the same share of its way to the waypoint per step (the slowest joint's
  // pace): the joints move along the straight line in joint space, which near a waypoint is the
  // tip's line; each at its own fastest pace would bend the path away from it, and the next
  // waypoint, solved from the bent path, would carry the bend on
  double pace = std::numeric_limits<double>::infinity();  // share of the way per second
  for (int j = 0; j < n; ++j) {
    const double e = std::abs(stream_q_goal_[j] - q_cmd_[j]);
    if (e < 1e-12) continue;
    const double vmax = speed_fraction_ * vmax_[j];
    // fastest speed that can still stop at the goal, never past it within one step
    const double v_stop = std::sqrt(2 * accel_ * e);
    pace = std::min(pace, std::min({vmax, v_stop, e / dt_}) / e);
  }
  for (int j = 0; j < n; ++j) {
    const double e = stream_q_goal_[j] - q_cmd_[j];
    const double v_des = std::isfinite(pace) ? pace * e : 0;
    const double v = std::clamp(v_des, v_cmd_[j] - accel_ * dt_, v_cmd_[j] + accel_ * dt_);
    v_cmd_[j] = v;
    q_cmd_[j] = std::clamp(q_cmd_[j] + v * dt_, ik_->lower()[j], ik_->upper()[j]);
    if (std::abs(stream_q_goal_[j] - q_cmd_[j]) > 1e-9 || std::abs(v) > 1e-9) arrived = false;
  }
  if (check_collisions_) {
    stream_sweep_m_ += sweep_m(q_prev, q_cmd_);
    if (stream_sweep_m_ >= collision_step_m_ || arrived) {
      stream_sweep_m_ = 0;
      ContactPair first;
      if (has_new(checker_->contacts(q_cmd_), stream_before_, &first)) {
        stream_status_ = MoveStatus::Collision;
        stream_message_ = "collision: " + describe({first}) + "; stopped";
        q_cmd_ = q_free_;
        v_cmd_.setZero();
        streaming_ = false;
        return;
      }
      q_free_ = q_cmd_;
    }
  }
  if (arrived && !(stream_waypoint_m_ == stream_goal_m_)) {
    stream_ik_pending_ = true;  // at a waypoint short of the goal (held back by a joint limit)
    arrived = false;
  }
  if (arrived) {
    q_cmd_ = stream_q_goal_;
    v_cmd_.setZero();
    streaming_ = false;
  }
}

void BulletPa10::do_advance(double dt_s) {
  if (!std::isfinite(dt_s)) throw std::invalid_argument("advance: time step is not finite");
  if (!(dt_s > 0) || !fault_.empty()) return;
  pending_s_ += dt_s;
  while (pending_s_ >= dt_ * (1 - 1e-9)) {
    if (!physics_ && !streaming_) {
      // kinematic and at rest: nothing moves but the clock
      const double steps = std::floor(pending_s_ / dt_ + 1e-9);
      time_s_ += steps * dt_;
      pending_s_ -= steps * dt_;
      break;
    }
    pending_s_ -= dt_;
    stream_step();
    if (!step_once()) return;
    if (physics_ && check_collisions_ && streaming_) {
      // contacts the path check did not foresee stop the stream too
      const auto& now = physics_->contacts();
      if (!now.empty()) {
        ContactPair first;
        if (has_new(now, stream_before_, &first)) {
          stream_status_ = MoveStatus::Collision;
          stream_message_ = "collision: " + describe({first}) + "; stopped";
          stop();
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// SimScene

std::vector<VisualShape> BulletPa10::shapes() const {
  std::vector<VisualShape> out;
  const std::vector<Pose>& bodies = bodies_at(q_);
  for (std::size_t b = 0; b < bodies.size(); ++b)
    for (const auto& v : chain_.bodies()[b].visuals) {
      VisualShape s;
      s.kind = v.kind;
      s.size = v.size * 1000;
      s.pose = scaled(bodies[b] * v.origin);
      s.rgb = v.rgb;
      s.role = v.role;
      out.push_back(s);
    }
  if (table_) {
    VisualShape t;
    t.kind = VisualShape::Kind::Box;
    t.size = table_max_mm_ - table_min_mm_;
    t.pose = Pose(Eigen::Translation3d(0.5 * (table_min_mm_ + table_max_mm_)));
    t.rgb = {0.42f, 0.45f, 0.50f};
    t.role = "table";
    out.push_back(t);
  }
  VisualShape f;
  f.kind = VisualShape::Kind::Box;
  f.size = Vec3(10000, 10000, 100);
  f.pose = Pose(Eigen::Translation3d(Vec3(0, 0, -50)));
  f.rgb = {0.30f, 0.30f, 0.30f};
  f.role = "floor";
  out.push_back(f);
  VisualShape ball;
  ball.kind = VisualShape::Kind::Sphere;
  ball.size = Vec3::Constant(target_radius_mm_);
  ball.pose = Pose(Eigen::Translation3d(target_mm_));
  ball.rgb = {0.9f, 0.05f, 0.05f};
  ball.role = "target";
  out.push_back(ball);
  return out;
}

Pose BulletPa10::mount_pose() const {
  const Pose m = chain_.frame_pose(bodies_at(q_), chain_.mount());
  Pose out = Pose::Identity();
  out.linear() = m.linear() * mount_home_rot_.transpose();
  out.translation() = m.translation() * 1000;
  return out;
}

Vec3 BulletPa10::tip_marker() const { return tip_m(q_) * 1000; }

// The ball stays where it is put: the engine places it (targets) and moves it (track.trajectory).
void BulletPa10::set_target(const Vec3& position_mm) {
  target_mm_ = position_mm;
  if (physics_) physics_->set_target(target_mm_ / 1000);
}

}  // namespace calfree::bullet_pa10
