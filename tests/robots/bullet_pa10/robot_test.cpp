// The bullet_pa10 robot: moves across the workspace in both dynamics modes, safety (box, largest
// move, limits, collisions, timeout), streaming, determinism across threads, the scene, config
// errors, and the plugin as the engine loads it.
#include "bullet_pa10.hpp"
#include "support.hpp"

#include <calfree/plugin.hpp>

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <thread>

namespace calfree::bullet_pa10 {
namespace {

using test::make_params;
constexpr double kDeg = M_PI / 180;
const std::vector<std::string> kModes = {"kinematic", "full"};

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE((text).find(part), std::string::npos) << "message: " << (text)

void expect_within_limits(const BulletPa10& r) {
  for (int j = 0; j < r.chain().dof(); ++j) {
    EXPECT_GE(r.joints()[j], r.chain().joints()[j].lower) << r.chain().joints()[j].name;
    EXPECT_LE(r.joints()[j], r.chain().joints()[j].upper) << r.chain().joints()[j].name;
  }
}

// Whether a tip goal is out of the PA-10-7C's reach with the tool held along +x: the wrist point
// (190 mm behind the tip) must be at least d_min from the shoulder, where d_min follows from the
// elbow limit (137 deg less the 1 deg IK margin); +-band: too close to call.
enum class Reach { Yes, No, Marginal };
Reach pa10_7c_reach(const Vec3& tip_mm) {
  const Vec3 wrist = tip_mm - Vec3(190, 0, 0);
  const double d = (wrist - Vec3(0, 0, 315)).norm();
  const double e1 = 136 * kDeg;
  const double dmin = std::sqrt(450.0 * 450 + 500.0 * 500 - 2 * 450.0 * 500 * std::cos(M_PI - e1));
  if (d > dmin + 3) return Reach::Yes;
  if (d < dmin - 3) return Reach::No;
  return Reach::Marginal;
}

// Visits a grid over the working region x 500..950, y -250..250, z 400..800 mm (serpentine),
// checking every reachable point within 1 mm and 0.5 deg.
struct GridStats {
  int reached = 0, unreachable = 0;
  double worst_mm = 0, worst_deg = 0;
};
GridStats visit_grid(BulletPa10& r, int nx, int ny, int nz) {
  GridStats s;
  for (int i = 0; i < nx; ++i)
    for (int jj = 0; jj < ny; ++jj)
      for (int kk = 0; kk < nz; ++kk) {
        const int j = i % 2 ? ny - 1 - jj : jj;
        const int k = (i * ny + jj) % 2 ? nz - 1 - kk : kk;
        const Vec3 goal(500 + 450.0 * i / (nx - 1), -250 + 500.0 * j / (ny - 1),
                        400 + 400.0 * k / (nz - 1));
        const Vec3 before = r.state().tip_mm;
        const MoveResult m = r.move_by(goal - before);
        const Reach reach = pa10_7c_reach(goal);
        if (reach == Reach::No) {
          EXPECT_EQ(m.status, MoveStatus::Unreachable) << goal.transpose();
          EXPECT_TRUE(r.state().tip_mm.isApprox(before)) << "an unreachable move moved the arm";
          ++s.unreachable;
          continue;
        }
        if (reach == Reach::Marginal && m.status == MoveStatus::Unreachable) continue;
        EXPECT_EQ(m.status, MoveStatus::Reached) << goal.transpose() << ": " << m.message;
        const double err = (r.state().tip_mm - goal).norm();
        EXPECT_LT(err, 1.0) << goal.transpose();
        EXPECT_LT(r.orientation_drift_rad() / kDeg, 0.5) << goal.transpose();
        EXPECT_TRUE(m.tip_mm.isApprox(r.state().tip_mm));
        expect_within_limits(r);
        s.worst_mm = std::max(s.worst_mm, err);
        s.worst_deg = std::max(s.worst_deg, r.orientation_drift_rad() / kDeg);
        ++s.reached;
      }
  return s;
}

std::string config_error(const std::map<std::string, ParamValue>& p) {
  try {
    BulletPa10 r(make_params(p));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// The SDK's contract reaches the real backend: a NaN time step is refused before Bullet steps,
// and the robot's clock and pose are untouched.
TEST(BulletPa10, NonFiniteTimeStepIsRefusedAndLeavesTheRobotAsItWas) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")}}));
  Robot& robot = r;
  const RobotState before = robot.state();
  EXPECT_THROW(robot.advance(std::nan("")), std::invalid_argument);
  const RobotState after = robot.state();
  EXPECT_EQ(after.time_s, before.time_s);
  EXPECT_EQ(after.tip_mm, before.tip_mm);
  robot.advance(0.01);
  EXPECT_GT(robot.state().time_s, before.time_s);
}

// --- home and scene --------------------------------------------------------------------

TEST(BulletPa10, HomeHasTheToolAlongXAtTheConventionalTip) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")}}));
  const RobotState s = r.state();
  EXPECT_LT((s.tip_mm - Vec3(450, 0, 600)).norm(), 0.1) << s.tip_mm.transpose();
  ASSERT_EQ(s.joints.size(), 7u);
  EXPECT_EQ(s.time_s, 0);
  // tool axis (the tip link's z) along +x of the base frame
  const Pose tip = r.chain().tip_pose(r.joints());
  EXPECT_LT((tip.linear().col(2) - Vec3::UnitX()).norm(), 1e-5);
  // the mount frame: at the marker centre, axes parallel to the base frame
  const Pose mount = r.mount_pose();
  EXPECT_TRUE(mount.linear().isIdentity(1e-12));
  EXPECT_TRUE(mount.translation().isApprox(r.tip_marker()));
  EXPECT_TRUE(r.tip_marker().isApprox(s.tip_mm));
}

TEST(BulletPa10, SceneHasEveryShapeWithRolesAndPoses) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")}}));
  ASSERT_TRUE(r.move_by(Vec3(100, 50, -30)).ok());
  std::map<std::string, int> roles;
  for (const auto& s : r.shapes()) {
    ++roles[s.role];
    if (s.role == "tip_marker") {
      EXPECT_TRUE(s.pose.translation().isApprox(r.tip_marker(), 1e-9));
      EXPECT_NEAR(s.size.x(), 12, 1e-9);
      EXPECT_EQ(s.rgb, Eigen::Vector3f(1, 1, 1));
    }
    if (s.role == "target") {
      EXPECT_TRUE(s.pose.translation().isApprox(r.target()));
    }
    if (s.role == "table") {
      EXPECT_NEAR(s.pose.translation().z() + s.size.z() / 2, 250, 1e-9);
    }
  }
  EXPECT_EQ(roles["tip_marker"], 1);
  EXPECT_EQ(roles["tool"], 2);  // plate and rod
  EXPECT_EQ(roles["link"], 8);  // base and 7 links
  EXPECT_EQ(roles["table"], 1);
  EXPECT_EQ(roles["floor"], 1);
  EXPECT_EQ(roles["target"], 1);
  // the mount follows the marker and stays parallel to the base frame
  EXPECT_TRUE(r.mount_pose().translation().isApprox(r.tip_marker()));
  EXPECT_LT(Eigen::AngleAxisd(r.mount_pose().linear()).angle(), 0.5 * kDeg);
}

// The ball starts at target.position_mm and stays where it is put, while time passes and the
// arm moves (the engine moves it; the backend has no motion of its own).
TEST(BulletPa10, TargetIsPlacedAndStays) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")},
                            {"target.position_mm", std::vector<double>{650, 20, 610}}}));
  EXPECT_TRUE(r.target().isApprox(Vec3(650, 20, 610)));
  EXPECT_EQ(r.target_radius_mm(), 20);
  r.set_target(Vec3(800, 0, 500));
  EXPECT_TRUE(r.target().isApprox(Vec3(800, 0, 500)));
  r.advance(0.5);
  r.move_by(Vec3(20, 0, 0));
  EXPECT_EQ(r.target(), Vec3(800, 0, 500));
  int balls = 0;
  for (const VisualShape& s : r.shapes())
    if (s.role == "target") {
      ++balls;
      EXPECT_TRUE(s.pose.translation().isApprox(Vec3(800, 0, 500)));
    }
  EXPECT_EQ(balls, 1);
}

// --- reaching across the workspace -------------------------------------------------------

TEST(BulletPa10, KinematicReachesTheWorkspaceGridWithin1mm) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")}, {"max_move_mm", 1000.0}}));
  const GridStats s = visit_grid(r, 6, 5, 5);
  // the corner x ~ 500, |y| < ~150, z < ~480 lies inside the PA-10's elbow limit
  EXPECT_GE(s.reached, 140);
  EXPECT_LE(s.unreachable, 6);
  RecordProperty("worst_tip_error_mm", std::to_string(s.worst_mm));
  RecordProperty("worst_drift_deg", std::to_string(s.worst_deg));
  std::printf("kinematic grid: %d reached, %d unreachable, worst %.4f mm, %.4f deg\n", s.reached,
              s.unreachable, s.worst_mm, s.worst_deg);
}

TEST(BulletPa10, FullDynamicsReachesTheWorkspaceGridWithin1mm) {
  BulletPa10 r(make_params({{"max_move_mm", 1000.0}}));
  ASSERT_EQ(r.dynamics(), Dynamics::Full);
  const GridStats s = visit_grid(r, 3, 3, 3);
  EXPECT_GE(s.reached, 25);
  std::printf("full grid: %d reached, %d unreachable, worst %.4f mm, %.4f deg\n", s.reached,
              s.unreachable, s.worst_mm, s.worst_deg);
}

TEST(BulletPa10, KinematicAndFullAgreeUpToTheSettleTolerance) {
  BulletPa10 kin(make_params({{"dynamics", std::string("kinematic")}}));
  BulletPa10 full(make_params({}));
  const Vec3 moves[] = {{50, 0, 0}, {0, -80, 40}, {120, 60, -100}, {-30, 30, 150}, {0, 0, -50}};
  for (const Vec3& d : moves) {
    const MoveResult a = kin.move_by(d), b = full.move_by(d);
    ASSERT_EQ(a.status, MoveStatus::Reached) << a.message;
    ASSERT_EQ(b.status, MoveStatus::Reached) << b.message;
    EXPECT_LT((a.tip_mm - b.tip_mm).norm(), 0.2 + 0.01);
    EXPECT_EQ(a.ik_iterations, b.ik_iterations);
    EXPECT_GT(b.ik_iterations, 0);
  }
  // full dynamics takes at least the trajectory's time, plus settling
  EXPECT_GE(full.state().time_s + 1e-9, kin.state().time_s);
  EXPECT_GT(kin.state().time_s, 0);
}

// --- safety ------------------------------------------------------------------------------

TEST(BulletPa10, MoveLeavingTheBoxIsClampedOrRefused) {
  for (const std::string& mode : kModes) {
    // the box's floor is z = 330 mm: from (700, 0, 600), 290 mm down leaves it
    BulletPa10 clamp(make_params({{"dynamics", mode}}));
    ASSERT_EQ(clamp.move_by(Vec3(250, 0, 0)).status, MoveStatus::Reached);
    const MoveResult c = clamp.move_by(Vec3(0, 0, -290));
    EXPECT_EQ(c.status, MoveStatus::Clamped) << c.message;
    EXPECT_CONTAINS(c.message, "left the workspace box");
    EXPECT_LT((c.commanded_mm - Vec3(700, 0, 330)).norm(), 0.02);
    EXPECT_LT((c.tip_mm - Vec3(700, 0, 330)).norm(), 1.0);
    EXPECT_TRUE(c.ok());

    BulletPa10 refuse(make_params({{"dynamics", mode}, {"out_of_box", std::string("refuse")}}));
    ASSERT_EQ(refuse.move_by(Vec3(250, 0, 0)).status, MoveStatus::Reached);
    const Vec3 before = refuse.state().tip_mm;
    const double t = refuse.state().time_s;
    const MoveResult f = refuse.move_by(Vec3(0, 0, -290));
    EXPECT_EQ(f.status, MoveStatus::Unreachable);
    EXPECT_CONTAINS(f.message, "refused: goal");
    EXPECT_CONTAINS(f.message, "leaves the workspace box; not moved");
    EXPECT_EQ(refuse.state().tip_mm, before);
    EXPECT_EQ(refuse.state().time_s, t);
  }
}

TEST(BulletPa10, LargestMoveIsShortenedOrRefused) {
  BulletPa10 clamp(make_params({{"dynamics", std::string("kinematic")}, {"max_move_mm", 50.0}}));
  const Vec3 start = clamp.state().tip_mm;
  const MoveResult c = clamp.move_by(Vec3(100, 0, 0));
  EXPECT_EQ(c.status, MoveStatus::Clamped);
  EXPECT_CONTAINS(c.message, "exceeds max_move_mm");
  EXPECT_LT((c.tip_mm - (start + Vec3(50, 0, 0))).norm(), 0.01);

  BulletPa10 refuse(make_params({{"dynamics", std::string("kinematic")},
                                 {"max_move_mm", 50.0},
                                 {"out_of_box", std::string("refuse")}}));
  const MoveResult f = refuse.move_by(Vec3(100, 0, 0));
  EXPECT_EQ(f.status, MoveStatus::Unreachable);
  EXPECT_CONTAINS(f.message, "refused: move of 100 mm exceeds max_move_mm");
  EXPECT_EQ(refuse.state().tip_mm, start);
}

TEST(BulletPa10, OutOfReachIsUnreachableAndDoesNotMove) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"dynamics", mode},
                              {"workspace.max_mm", std::vector<double>{3000, 3000, 3000}},
                              {"max_move_mm", 5000.0}}));
    const Eigen::VectorXd q = r.joints();
    const MoveResult m = r.move_by(Vec3(1200, 0, 0));  // x = 1650 mm: beyond the arm's 1.3 m
    EXPECT_EQ(m.status, MoveStatus::Unreachable) << mode;
    EXPECT_CONTAINS(m.message, "no joint solution");
    EXPECT_EQ(r.joints(), q);
    // the waypoint chain stops a step behind the line; the goal alone is tried from here and
    // from home, each within ik.max_iterations
    EXPECT_GT(m.ik_iterations, 0);
    EXPECT_LE(m.ik_iterations, 3 * 100);
    // and the arm still moves afterwards
    EXPECT_EQ(r.move_by(Vec3(20, 0, 0)).status, MoveStatus::Reached);
  }
}

TEST(BulletPa10, MoveIntoTheTableIsACollision) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(
        make_params({{"dynamics", mode}, {"workspace.min_mm", std::vector<double>{400, -350, 0}}}));
    ASSERT_EQ(r.move_by(Vec3(250, 0, -150)).status, MoveStatus::Reached);  // (700, 0, 450)
    const MoveResult m = r.move_by(Vec3(0, 0, -250));                      // into the table top
    EXPECT_EQ(m.status, MoveStatus::Collision) << mode << ": " << m.message;
    EXPECT_CONTAINS(m.message, "with table");
    // stopped short of the table top (z = 250 mm; the marker's radius is 12 mm)
    EXPECT_GT(m.tip_mm.z(), 250 + 12 - 1);
    EXPECT_LT(m.tip_mm.z(), 450);
    expect_within_limits(r);
    // the arm backs out again
    EXPECT_EQ(r.move_by(Vec3(0, 0, 100)).status, MoveStatus::Reached) << mode;
  }
}

TEST(BulletPa10, SelfCollisionIsDetected) {
  // W1 folded back to 160 deg puts the flange and tool into the forearm
  const std::string m =
      config_error({{"home_deg", std::vector<double>{0, 0, 0, 30, 0, 160, 0}},
                    {"workspace.min_mm", std::vector<double>{-2000, -2000, -2000}},
                    {"workspace.max_mm", std::vector<double>{2000, 2000, 2000}}});
  EXPECT_CONTAINS(m, "robot.home_deg: the arm collides at home: link 'link5' with link 'link7'");
  // the test arm folds its hand into its own base column when sent next to it
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params(test::test_arm({{"dynamics", mode},
                                             {"table.enabled", false},
                                             {"workspace.min_mm", std::vector<double>{0, -350, 0}},
                                             {"max_move_mm", 1000.0}})));
    const MoveResult c = r.move_by(Vec3(60, 0, 100) - r.state().tip_mm);  // inside the column
    EXPECT_EQ(c.status, MoveStatus::Collision) << mode << ": " << c.message;
    EXPECT_CONTAINS(c.message, "collision: link 'base' with link 'hand'");
  }
}

TEST(BulletPa10, TimeoutIsReportedNotAHang) {
  BulletPa10 r(make_params({{"motor.position_gain", 0.0},
                            {"motor.velocity_gain", 0.05},
                            {"settle.tip_mm", 0.001},
                            {"settle.timeout_s", 0.1}}));
  const MoveResult m = r.move_by(Vec3(50, 0, 0));
  EXPECT_EQ(m.status, MoveStatus::Timeout);
  EXPECT_CONTAINS(m.message, "did not settle within 0.1 s");
  EXPECT_FALSE(m.ok());
}

TEST(BulletPa10, JointLimitsAreNeverExceeded) {
  // drive toward goals that need joints at their limits, sampling the state all along
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"dynamics", mode}, {"max_move_mm", 1000.0}}));
    const Vec3 goals[] = {{500, 0, 420}, {500, 250, 800}, {950, -250, 400}, {420, 0, 340}};
    for (const Vec3& g : goals) {
      r.move_by(g - r.state().tip_mm);
      expect_within_limits(r);
      r.set_goal(g + Vec3(-60, 0, -60));
      for (int i = 0; i < 150; ++i) {
        r.advance(0.01);
        expect_within_limits(r);
      }
    }
  }
}

// --- streaming ---------------------------------------------------------------------------

TEST(BulletPa10, StreamedGoalIsFollowedWithinVelocityLimits) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"dynamics", mode}}));
    const Vec3 goal = r.state().tip_mm + Vec3(80, -40, 30);
    r.set_goal(goal);
    EXPECT_EQ(r.state().time_s, 0) << "set_goal must return at once";
    EXPECT_TRUE(r.state().moving);
    Eigen::VectorXd prev = r.joints();
    const double dt = 0.002;
    for (int i = 0; i < 2000 && r.state().moving; ++i) {
      r.advance(dt);
      for (int j = 0; j < 7; ++j) {
        const double v = std::abs(r.joints()[j] - prev[j]) / dt;
        // kinematic: exactly within speed_fraction of the limit; full: within the limit
        const double cap = mode == "kinematic" ? 0.5 * r.chain().joints()[j].velocity + 1e-9
                                               : r.chain().joints()[j].velocity;
        EXPECT_LE(v, cap) << mode << " joint " << j << " step " << i;
      }
      prev = r.joints();
    }
    EXPECT_FALSE(r.state().moving) << mode;
    EXPECT_LT((r.state().tip_mm - goal).norm(), 1.0) << mode;
    EXPECT_LT(r.orientation_drift_rad() / kDeg, 0.5);
    EXPECT_EQ(r.stream_status(), MoveStatus::Reached);
  }
}

// A streamed goal far away is reached along the tip's straight line, as move_by's are: the
// tracking loop's first goal is 300 mm from home, and joint-space motion (each joint at its own
// pace) swung the tip 250 mm off this line on the way, out of narrow cameras' view.
TEST(BulletPa10, FarStreamedGoalIsReachedAlongTheTipsStraightLine) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"dynamics", mode}}));
    const Vec3 start = r.state().tip_mm, goal = start + Vec3(310, 60, 10);
    r.set_goal(goal);
    double off_line = 0;
    for (int i = 0; i < 1000 && r.state().moving; ++i) {
      r.advance(0.01);
      const Vec3 d = r.state().tip_mm - start, u = (goal - start).normalized();
      off_line = std::max(off_line, (d - d.dot(u) * u).norm());
    }
    EXPECT_LT((r.state().tip_mm - goal).norm(), 1.0) << mode;
    EXPECT_LT(off_line, 10) << mode;
    RecordProperty(mode + "_off_line_mm", std::to_string(off_line));
  }
}

TEST(BulletPa10, NewestStreamedGoalWinsAndStopHolds) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")}}));
  const Vec3 start = r.state().tip_mm;
  r.set_goal(start + Vec3(100, 0, 0));
  r.advance(0.05);
  r.set_goal_by(Vec3(0, 0, 60));  // replaces the first goal
  const Vec3 second = r.state().tip_mm + Vec3(0, 0, 60);
  for (int i = 0; i < 300; ++i) r.advance(0.01);
  EXPECT_LT((r.state().tip_mm - second).norm(), 1.0);
  r.set_goal(start);
  r.advance(0.05);
  r.stop();
  const Vec3 held = r.state().tip_mm;
  r.advance(1.0);
  EXPECT_EQ(r.state().tip_mm, held);
  EXPECT_FALSE(r.state().moving);
  r.stop();  // any number of times
}

TEST(BulletPa10, AdvanceLetsRobotTimePass) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"dynamics", mode}}));
    const Vec3 tip = r.state().tip_mm;
    for (int i = 0; i < 10; ++i) r.advance(1.0 / 30);       // a control period of 33.3 ms
    EXPECT_NEAR(r.state().time_s, 1.0 / 3, 0.002) << mode;  // whole 2 ms steps
    EXPECT_LT((r.state().tip_mm - tip).norm(), 0.05) << mode << ": the arm holds still";
    EXPECT_THROW(r.advance(std::numeric_limits<double>::infinity()), std::invalid_argument);
    r.advance(-1);  // no time
    EXPECT_NEAR(r.state().time_s, 1.0 / 3, 0.002);
  }
  BulletPa10 k(make_params({{"dynamics", std::string("kinematic")}}));
  k.advance(3600);  // an hour at rest passes at once
  EXPECT_NEAR(k.state().time_s, 3600, 1e-6);
}

TEST(BulletPa10, StreamingIntoTheTableStops) {
  BulletPa10 r(make_params({{"dynamics", std::string("kinematic")},
                            {"workspace.min_mm", std::vector<double>{400, -350, 0}}}));
  r.set_goal(Vec3(700, 0, 100));
  for (int i = 0; i < 600; ++i) r.advance(0.01);
  EXPECT_EQ(r.stream_status(), MoveStatus::Collision);
  EXPECT_CONTAINS(r.stream_message(), "with table");
  EXPECT_FALSE(r.state().moving);
  EXPECT_GT(r.state().tip_mm.z(), 250);
}

// --- determinism -------------------------------------------------------------------------

std::vector<double> run_episode(const std::string& mode) {
  BulletPa10 r(make_params({{"dynamics", mode}}));
  std::vector<double> out;
  const Vec3 moves[] = {{50, 0, 0}, {0, 60, -40}, {-80, -20, 100}, {30, 30, 30}};
  for (const Vec3& d : moves) {
    const MoveResult m = r.move_by(d);
    out.insert(out.end(), m.tip_mm.data(), m.tip_mm.data() + 3);
    out.insert(out.end(), r.joints().data(), r.joints().data() + r.joints().size());
  }
  r.set_goal(r.state().tip_mm + Vec3(40, -40, 0));
  for (int i = 0; i < 50; ++i) r.advance(0.01);
  out.insert(out.end(), r.joints().data(), r.joints().data() + r.joints().size());
  out.push_back(r.state().time_s);
  return out;
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(BulletPa10, TwoThreadsMatchSequentialRunsBitForBit) {
  for (const std::string& mode : kModes) {
    const std::vector<double> seq1 = run_episode(mode), seq2 = run_episode(mode);
    ASSERT_TRUE(bitwise_equal(seq1, seq2)) << mode << ": fresh worlds differ";
    std::vector<double> t1, t2;
    std::thread a([&] { t1 = run_episode(mode); });
    std::thread b([&] { t2 = run_episode(mode); });
    a.join();
    b.join();
    EXPECT_TRUE(bitwise_equal(t1, seq1)) << mode;
    EXPECT_TRUE(bitwise_equal(t2, seq1)) << mode;
  }
}

// --- other models ------------------------------------------------------------------------

TEST(BulletPa10, Pa10_6cLoadsAndMoves) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params({{"model", std::string("pa10_6c")}, {"dynamics", mode}}));
    ASSERT_EQ(r.chain().dof(), 6);
    EXPECT_LT((r.state().tip_mm - Vec3(450, 0, 600)).norm(), 0.1);
    EXPECT_TRUE(r.mount_pose().linear().isIdentity(1e-9));
    for (const Vec3& d : {Vec3(100, 0, 0), Vec3(0, 100, 50), Vec3(150, -150, -100)}) {
      const Vec3 goal = r.state().tip_mm + d;
      const MoveResult m = r.move_by(d);
      EXPECT_EQ(m.status, MoveStatus::Reached) << mode << ": " << m.message;
      EXPECT_LT((m.tip_mm - goal).norm(), 1.0);
      EXPECT_LT(r.orientation_drift_rad() / kDeg, 0.5);
    }
  }
}

TEST(BulletPa10, TestArmLoadsAndMoves) {
  for (const std::string& mode : kModes) {
    BulletPa10 r(make_params(test::test_arm({{"dynamics", mode}})));
    ASSERT_EQ(r.chain().dof(), 4);
    EXPECT_LT((r.state().tip_mm - Vec3(650, 0, 646.41)).norm(), 0.1);
    for (const Vec3& d : {Vec3(50, 0, 0), Vec3(0, 80, 0), Vec3(-40, -40, -60)}) {
      const Vec3 goal = r.state().tip_mm + d;
      const MoveResult m = r.move_by(d);
      EXPECT_EQ(m.status, MoveStatus::Reached) << mode << ": " << m.message;
      EXPECT_LT((m.tip_mm - goal).norm(), 1.0);
    }
  }
}

// --- configuration errors ----------------------------------------------------------------

TEST(BulletPa10Config, BadUrdfIsAConfigErrorAtTheModelKey) {
  const auto dir = test::temp_dir("config");
  const std::string text = test::read_file(test::data_dir() + "/test_arm.urdf");
  std::string bad = text;
  bad.replace(bad.find("type=\"revolute\""), 15, "type=\"floating\"");
  test::write_file(dir / "bad.urdf", bad);
  const std::string m = config_error(test::test_arm({{"model", (dir / "bad.urdf").string()}}));
  EXPECT_EQ(m.rfind("test.yaml:", 0), 0u) << m;  // where the value was set
  EXPECT_CONTAINS(m, ":3: robot.model: URDF '" + (dir / "bad.urdf").string() +
                         "': joint 'J1' has type floating; only revolute, continuous and fixed "
                         "joints are supported");
  std::filesystem::remove_all(dir);
}

TEST(BulletPa10Config, RelativeModelPathsResolveAgainstTheConfigFile) {
  BulletPa10 r(make_params(test::test_arm()));  // model: test_arm.urdf, next to "test.yaml"
  EXPECT_EQ(r.chain().name(), "test_arm");
  const std::string m = config_error(test::test_arm({{"model", std::string("missing.urdf")}}));
  EXPECT_EQ(m.rfind("test.yaml:", 0), 0u) << m;
  EXPECT_CONTAINS(m, ":3: robot.model: cannot read URDF '" + test::data_dir() +
                         "/missing.urdf': No such file or directory");
}

TEST(BulletPa10Config, UnknownBundledModelNamesWhatWasTried) {
  const std::string m = config_error({{"model", std::string("pa11")}});
  EXPECT_CONTAINS(m, "robot.model: no bundled model 'pa11' (tried ");
  EXPECT_CONTAINS(m, "share/calfree/models/pa11.urdf");
}

TEST(BulletPa10Config, MissingTipLinkIsAConfigError) {
  const std::string m = config_error({{"tip_link", std::string("flange")}});
  EXPECT_CONTAINS(m, "robot.model: URDF '");
  EXPECT_CONTAINS(m, "has no link 'flange' (tip_link); its links: base_link, link1");
}

TEST(BulletPa10Config, BadHomeIsAConfigError) {
  EXPECT_CONTAINS(config_error({{"home_deg", std::vector<double>{0, 0, 0}}}),
                  "robot.home_deg: has 3 values; the model has 7 joints (S1, S2, S3, E1, E2, W1, "
                  "W2)");
  EXPECT_CONTAINS(config_error({{"home_deg", std::vector<double>{0, 100, 0, 0, 0, 0, 0}}}),
                  "robot.home_deg: joint S2 = 100 deg lies outside its limits [-91, 91] deg");
  EXPECT_CONTAINS(config_error({{"home_deg", std::vector<double>{0, 0, 0, 0, 0, 0, 0}}}),
                  "robot.home_deg: puts the tip at (0.0, 0.0, 1455.0) mm, outside the workspace "
                  "box");
  EXPECT_CONTAINS(config_error({{"workspace.max_mm", std::vector<double>{0, 0, 0}}}),
                  "robot.workspace.max_mm: must be above workspace.min_mm on every axis");
}

// --- the plugin, as the engine loads it ----------------------------------------------------

TEST(BulletPa10Plugin, RegistersAndBuildsARobotWithTheBundledModel) {
  void* h = dlopen(CALFREE_BULLET_PA10_PLUGIN, RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(h, nullptr) << dlerror();
  const auto* abi = static_cast<const calfree::PluginAbi*>(dlsym(h, CALFREE_PLUGIN_ABI_NAME));
  ASSERT_NE(abi, nullptr);
  EXPECT_EQ(calfree::abi_mismatch(*abi), "");
  using Entry = const PluginManifest* (*)();
  auto entry = reinterpret_cast<Entry>(dlsym(h, CALFREE_PLUGIN_ENTRY_NAME));
  ASSERT_NE(entry, nullptr);
  const PluginManifest* m = entry();
  EXPECT_EQ(m->kind, PluginKind::Robot);
  EXPECT_STREQ(m->name, "bullet_pa10");
  const Schema schema = m->schema();
  for (const auto& s : schema) {
    EXPECT_FALSE(s.doc.empty()) << s.key;
    EXPECT_TRUE(s.fallback.has_value()) << s.key;
  }
  Params p("robot");
  for (const auto& s : schema) p.set(s.key, {*s.fallback, "default", ""});
  p.set("dynamics", {std::string("kinematic"), "default", ""});
  // the plugin finds pa10_7c in <plugin dir>/../../../share/calfree/models
  std::unique_ptr<Robot> robot(m->make_robot(p));
  ASSERT_NE(robot->scene(), nullptr);
  EXPECT_EQ(robot->move_by(Vec3(50, 0, 0)).status, MoveStatus::Reached);
  EXPECT_LT((robot->state().tip_mm - Vec3(500, 0, 600)).norm(), 0.1);
  robot.reset();
  dlclose(h);
}

}  // namespace
}  // namespace calfree::bullet_pa10
