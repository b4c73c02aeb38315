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

std::string resolve_model(const Params& p) {
  const std::string& m = p.text("model");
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

Chain load_chain(const Params& p) {
  const std::string file = resolve_model(p);
  try {
    return Chain::from_file(file, p.text("tip_link"), p.text("mount_link"),
                            {p.vec3("tip_offset_mm") / 1000, p.number("marker.radius_mm") / 1000});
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
Eigen::VectorXd home_posture(const Params& p, const Chain& chain) {
  const Vec3 box_min = p.vec3("workspace.min_mm"), box_max = p.vec3("workspace.max_mm");
  if ((box_min.array() >= box_max.array()).any())
    p.fail("workspace.max_mm", "must be above workspace.min_mm on every axis");
  if (p.flag("table.enabled") &&
      (p.vec3("table.min_mm").array() >= p.vec3("table.max_mm").array()).any())
    p.fail("table.max_mm", "must be above table.min_mm on every axis");
  const int n = chain.dof();
  std::vector<double> home_deg = p.numbers("home_deg");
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

Schema BulletPa10::schema() {
  using namespace param;
  const double inf = std::numeric_limits<double>::infinity();
  return {
      text("model", "pa10_7c",
           "URDF file (relative to this config file) or bundled model: pa10_7c, pa10_6c"),
      text("tip_link", "tip",
           "URDF link that carries the tip (the centre of the white marker): its origin + "
           "tip_offset_mm"),
      vec3("tip_offset_mm", {0, 0, 0}, "mm",
           "the tip in tip_link's frame (e.g. a tool's length along a bare flange's axis)"),
      number("marker.radius_mm", 12, "mm",
             "radius of the white marker sphere added at the tip when tip_link has no visual "
             "(one that has is the marker itself)",
             1, 500),
      text("mount_link", "camera_mount",
           "URDF link whose origin is the camera mount frame's origin"),
      numbers("home_deg", {}, "deg",
              "joint angles at home; [] = the model's own (pa10_7c, pa10_6c: tip at "
              "(450, 0, 600) mm, tool along +x; zeros for other URDFs)"),
      text("dynamics", "full",
           "full: joint motors through Bullet's dynamics; kinematic: joints set directly (fast)",
           {"full", "kinematic"}),
      number("time_step_s", 0.002, "s", "fixed simulation time step", 1e-4, 0.05),
      number("gravity_m_s2", 9.81, "m/s^2", "gravity along -z", 0, 100),
      integer("solver_iterations", 30, "", "Bullet constraint solver iterations per step", 1, 1000),
      number("motor.position_gain", 0.2, "",
             "joint motor kp: fraction of the position error corrected per step", 0, 1),
      number("motor.velocity_gain", 1.0, "", "joint motor kd: weight of the velocity error", 0, 10),
      number("speed_fraction", 0.5, "",
             "fraction of each joint's velocity limit that trajectories use", 0.01, 1),
      number("accel_rad_s2", 4, "rad/s^2", "joint acceleration bound of trajectories", 0.01, 1000),
      number("settle.tip_mm", 0.2, "mm",
             "a move has settled when the tip is this close to its "
             "goal",
             1e-4, 100),
      number("settle.speed_mm_s", 2, "mm/s", "... and moves slower than this", 1e-4, 1e4),
      number("settle.timeout_s", 2, "s",
             "robot time allowed after a trajectory ends to settle; then the move times out", 0,
             1000),
      vec3("workspace.min_mm", {400, -350, 330}, "mm", "lower corner of the box the tip stays in"),
      vec3("workspace.max_mm", {1050, 350, 900}, "mm", "upper corner of the box the tip stays in"),
      number("path_step_mm", 20, "mm",
             "moves follow the tip's straight line through IK waypoints this far apart", 0.1, 1e4),
      number("max_move_mm", 600, "mm",
             "largest single move_by (600: every point of the default target box from home)", 1e-3,
             inf),
      text("out_of_box", "clamp",
           "a move leaving the box or longer than max_move_mm: clamp (cut to it, status "
           "clamped) or refuse (not made, status unreachable)",
           {"clamp", "refuse"}),
      integer("ik.max_iterations", 100, "",
              "inverse kinematics iterations before a goal counts as unreachable", 1, 100000),
      number("ik.tolerance_mm", 0.01, "mm", "IK position residual that counts as solved", 1e-6, 10),
      number("ik.orientation_tolerance_deg", 0.01, "deg",
             "IK orientation residual that counts as solved", 1e-6, 10),
      number("ik.orientation_weight_mm", 200, "mm",
             "length that one radian of orientation error weighs in IK", 1e-3, 1e5),
      number("ik.damping_mm", 10, "mm",
             "largest damped-least-squares damping, reached at a singularity (it grows as the "
             "smallest singular value falls below 3x this)",
             0, 1e4),
      number("ik.posture_gain", 0.2, "",
             "null-space pull toward the home posture, fraction per IK iteration", 0, 1),
      number("ik.limit_margin_deg", 1, "deg", "IK solutions stay this far inside the joint limits",
             0, 90),
      flag("ik.hold_orientation", true,
           "hold the tool's home orientation (false: position only, for arms with fewer than 6 "
           "joints)"),
      flag("collision.self", true, "detect collisions of the arm with itself (non-adjacent links)"),
      flag("collision.world", true, "detect collisions of the arm with the table and the floor"),
      number("collision.step_mm", 10, "mm",
             "largest motion of any point of the arm between collision checks along a path", 0.1,
             1000),
      number("collision.margin_mm", 1, "mm",
             "Bullet collision margin of the convex shapes (inside their outer size)", 0, 50),
      number("collision.tolerance_mm", 0, "mm",
             "penetration deeper than this counts as a collision", 0, 100),
      flag("table.enabled", true, "put a table (a solid box) under the working region"),
      vec3("table.min_mm", {350, -600, 0}, "mm", "lower corner of the table"),
      vec3("table.max_mm", {1150, 600, 250}, "mm", "upper corner of the table (z: its top)"),
      vec3("target.position_mm", {700, 0, 600}, "mm", "initial centre of the red target ball"),
      number("target.radius_mm", 20, "mm", "radius of the target ball", 1, 500),
  };
}

void BulletPa10::validate(const Params& p) { home_posture(p, load_chain(p)); }

BulletPa10::BulletPa10(const Params& p)
    : chain_(load_chain(p)),
      dynamics_(p.text("dynamics") == "kinematic" ? Dynamics::Kinematic : Dynamics::Full),
      dt_(p.number("time_step_s")),
      speed_fraction_(p.number("speed_fraction")),
      accel_(p.number("accel_rad_s2")),
      settle_tip_m_(p.number("settle.tip_mm") / 1000),
      settle_speed_m_s_(p.number("settle.speed_mm_s") / 1000),
      settle_timeout_s_(p.number("settle.timeout_s")),
      box_min_mm_(p.vec3("workspace.min_mm")),
      box_max_mm_(p.vec3("workspace.max_mm")),
      max_move_mm_(p.number("max_move_mm")),
      refuse_(p.text("out_of_box") == "refuse"),
      collision_step_m_(p.number("collision.step_mm") / 1000),
      path_step_m_(p.number("path_step_mm") / 1000),
      check_collisions_(p.flag("collision.self") || p.flag("collision.world")),
      table_(p.flag("table.enabled")),
      table_min_mm_(p.vec3("table.min_mm")),
      table_max_mm_(p.vec3("table.max_mm")),
      target_mm_(p.vec3("target.position_mm")),
      target_radius_mm_(p.number("target.radius_mm")) {
  const int n = chain_.dof();
  ik_options_.max_iterations = static_cast<int>(p.integer("ik.max_iterations"));
  ik_options_.tolerance_m = p.number("ik.tolerance_mm") / 1000;
  ik_options_.tolerance_rad = p.number("ik.orientation_tolerance_deg") * kDeg;
  ik_options_.orientation_weight_m = p.number("ik.orientation_weight_mm") / 1000;
  ik_options_.damping_m = p.number("ik.damping_mm") / 1000;
  ik_options_.singular_m = 3 * ik_options_.damping_m;
  ik_options_.posture_gain = p.number("ik.posture_gain");
  ik_options_.limit_margin_rad = p.number("ik.limit_margin_deg") * kDeg;
  ik_options_.hold_orientation = p.flag("ik.hold_orientation");
  ik_ = std::make_unique<Ik>(chain_, ik_options_);

  vmax_.resize(n);
  for (int j = 0; j < n; ++j) vmax_[j] = chain_.joints()[j].velocity;

  q_home_ = home_posture(p, chain_);
  tip_home_ = chain_.tip_pose(q_home_);
  {
    std::vector<Pose> bodies;
    chain_.body_poses(q_home_, bodies);
    mount_home_rot_ = chain_.frame_pose(bodies, chain_.mount()).linear();
  }

  WorldOptions wo;
  wo.time_step_s = dt_;
  wo.gravity_m_s2 = p.number("gravity_m_s2");
  wo.solver_iterations = static_cast<int>(p.integer("solver_iterations"));
  wo.position_gain = p.number("motor.position_gain");
  wo.velocity_gain = p.number("motor.velocity_gain");
  wo.table = table_;
  wo.table_box = {table_min_mm_ / 1000, table_max_mm_ / 1000};
  wo.self_collision = p.flag("collision.self");
  wo.world_collision = p.flag("collision.world");
  wo.margin_m = p.number("collision.margin_mm") / 1000;
  wo.tolerance_m = p.number("collision.tolerance_mm") / 1000;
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
