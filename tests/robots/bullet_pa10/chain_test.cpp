// The URDF chain (urdfdom), its kinematics, the btMultiBody built from it, IK and trajectories.
#include "chain.hpp"
#include "ik.hpp"
#include "support.hpp"
#include "world.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace calfree::bullet_pa10 {
namespace {

constexpr double kDeg = M_PI / 180;
const std::string kModels = CALFREE_MODELS_SOURCE_DIR;

Chain pa10_7c() { return Chain::from_file(kModels + "/pa10_7c.urdf", "tip", "camera_mount"); }

Eigen::VectorXd random_q(const Chain& c, Rng& rng, double fraction = 0.8) {
  Eigen::VectorXd q(c.dof());
  for (int j = 0; j < c.dof(); ++j) {
    const auto& jt = c.joints()[j];
    std::uniform_real_distribution<double> u(fraction * jt.lower, fraction * jt.upper);
    q[j] = u(rng);
  }
  return q;
}

TEST(Chain, Pa10_7cHasTheDesignData) {
  const Chain c = pa10_7c();
  ASSERT_EQ(c.dof(), 7);
  const char* names[] = {"S1", "S2", "S3", "E1", "E2", "W1", "W2"};
  const double limits[] = {177, 91, 174, 137, 255, 165, 255};
  const double vel[] = {1, 1, 2, 2, 2 * M_PI, 2 * M_PI, 2 * M_PI};
  const double mass[] = {9.78, 8.41, 3.51, 4.31, 3.45, 1.46};
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(c.joints()[j].name, names[j]);
    EXPECT_NEAR(c.joints()[j].upper / kDeg, limits[j], 1e-4);
    EXPECT_NEAR(c.joints()[j].lower / kDeg, -limits[j], 1e-4);
    EXPECT_NEAR(c.joints()[j].velocity, vel[j], 1e-5);
    if (j < 6) {
      EXPECT_NEAR(c.bodies()[j + 1].mass, mass[j], 1e-9) << names[j];
    }
  }
  EXPECT_NEAR(c.bodies()[0].mass, 3.04, 1e-9);
  // the flange body carries link7 (0.24 kg) and the tool (plate, rod, marker)
  EXPECT_GT(c.bodies()[7].mass, 0.24 + 0.1);
  EXPECT_LT(c.bodies()[7].mass, 0.24 + 0.2);
  // zero pose: straight up; 0.315 + 0.45 + 0.5 + 0.08 to the flange, 0.11 to the marker centre
  const Pose tip = c.tip_pose(Eigen::VectorXd::Zero(7));
  EXPECT_TRUE(tip.translation().isApprox(Vec3(0, 0, 1.455), 1e-12));
  EXPECT_EQ(c.mount().body, c.tip().body);
  EXPECT_TRUE(c.mount().in_body.isApprox(c.tip().in_body));
  // roles: the tip marker is the tip link's sphere, the plate and rod are tool
  int markers = 0, tools = 0;
  for (const auto& v : c.bodies()[7].visuals) {
    markers += v.role == "tip_marker";
    tools += v.role == "tool";
    if (v.role == "tip_marker") {
      EXPECT_EQ(v.kind, VisualShape::Kind::Sphere);
      EXPECT_NEAR(v.size.x(), 0.012, 1e-12);
      EXPECT_EQ(v.rgb, Eigen::Vector3f(1, 1, 1));
    }
  }
  EXPECT_EQ(markers, 1);
  EXPECT_EQ(tools, 2);
}

TEST(Chain, Pa10_6cAndTestArmLoad) {
  const Chain c6 = Chain::from_file(kModels + "/pa10_6c.urdf", "tip", "camera_mount");
  ASSERT_EQ(c6.dof(), 6);
  EXPECT_NEAR(c6.joints()[5].upper / kDeg, 360, 1e-4);
  EXPECT_TRUE(c6.tip_pose(Eigen::VectorXd::Zero(6))
                  .translation()
                  .isApprox(Vec3(0, 0, 0.317 + 0.45 + 0.48 + 0.07 + 0.11), 1e-12));
  const Chain arm = Chain::from_file(test::data_dir() + "/test_arm.urdf", "tip", "tip");
  ASSERT_EQ(arm.dof(), 4);
  EXPECT_TRUE(arm.tip_pose(Eigen::VectorXd::Zero(4))
                  .translation()
                  .isApprox(Vec3(0, 0, 0.3 + 0.4 + 0.35 + 0.1), 1e-12));
}

// A bare flange (the UR-like arm's tool0 has no visual): the tip is the flange frame moved by
// the offset, and a white sphere there is the marker, drawn but not a collision shape.
TEST(Chain, BareTipLinkGetsAMarkerSphereAtTheOffsetTip) {
  const std::string urdf = test::data_dir() + "/ur_arm.urdf";
  const Chain flange = Chain::from_file(urdf, "tool0", "tool0");
  const Chain c = Chain::from_file(urdf, "tool0", "tool0", {Vec3(0.01, 0, 0.1), 0.015});
  ASSERT_EQ(c.dof(), 6);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(6, 0.3);
  const Pose f = flange.tip_pose(q);
  EXPECT_TRUE(c.tip_pose(q).translation().isApprox(f * Vec3(0.01, 0, 0.1), 1e-12));
  EXPECT_TRUE(c.tip_pose(q).linear().isApprox(f.linear(), 1e-12));
  EXPECT_TRUE(c.mount().in_body.isApprox(flange.mount().in_body));  // the mount stays
  // zero pose: straight up, the flange axis along +y, 0.10915 + 0.0823 out from the base axis
  EXPECT_TRUE(flange.tip_pose(Eigen::VectorXd::Zero(6))
                  .translation()
                  .isApprox(Vec3(0, 0.10915 + 0.0823, 0.089159 + 0.425 + 0.39225 + 0.09465), 1e-9));
  const Body& last = c.bodies().back();
  int markers = 0;
  for (const auto& v : last.visuals)
    if (v.role == "tip_marker") {
      ++markers;
      EXPECT_EQ(v.kind, VisualShape::Kind::Sphere);
      EXPECT_NEAR(v.size.x(), 0.015, 1e-12);
      EXPECT_EQ(v.rgb, Eigen::Vector3f(1, 1, 1));
      EXPECT_TRUE(v.origin.translation().isApprox(c.tip().in_body.translation(), 1e-12));
    }
  EXPECT_EQ(markers, 1);
  EXPECT_EQ(last.collisions.size(), flange.bodies().back().collisions.size());
  EXPECT_EQ(last.visuals.size(), flange.bodies().back().visuals.size());  // both have one
}

TEST(Chain, InertiasComeFromThePrimitives) {
  const Chain c = pa10_7c();
  // link3, the upper arm: a solid cylinder of 3.51 kg, r = 0.055 m, 0.31 m long
  const auto& I = c.bodies()[3].inertia;
  const double m = 3.51, r = 0.055, h = 0.31;
  EXPECT_NEAR(I(0, 0), m * (3 * r * r + h * h) / 12, 1e-6);  // 6 digits in the URDF
  EXPECT_NEAR(I(2, 2), m * r * r / 2, 1e-6);
  EXPECT_NEAR(I(0, 1), 0, 1e-12);
  EXPECT_NEAR(c.bodies()[3].com.z(), 0.225, 1e-12);
}

TEST(Chain, JacobianMatchesFiniteDifferences) {
  const Chain c = pa10_7c();
  Rng rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = random_q(c, rng);
    std::vector<Pose> bodies;
    Pose tip;
    Eigen::Matrix<double, 6, Eigen::Dynamic> J;
    c.tip_jacobian(q, bodies, tip, J);
    const double h = 1e-7;
    for (int j = 0; j < c.dof(); ++j) {
      Eigen::VectorXd qh = q;
      qh[j] += h;
      const Pose t2 = c.tip_pose(qh);
      const Vec3 dp = (t2.translation() - tip.translation()) / h;
      const Eigen::AngleAxisd aa(t2.linear() * tip.linear().transpose());
      const Vec3 dw = aa.angle() * aa.axis() / h;
      EXPECT_LT((dp - J.block<3, 1>(0, j)).norm(), 1e-5) << "joint " << j;
      EXPECT_LT((dw - J.block<3, 1>(3, j)).norm(), 1e-5) << "joint " << j;
    }
  }
}

TEST(Chain, BulletMultibodyMatchesTheChain) {
  // The btMultiBody (COM frames, principal axes, Bullet's joint conventions) must put every
  // body where the chain's own forward kinematics does.
  for (const std::string& file : {kModels + "/pa10_7c.urdf", kModels + "/pa10_6c.urdf",
                                  test::data_dir() + "/test_arm.urdf"}) {
    const Chain c = Chain::from_file(file, "tip", "tip");
    WorldOptions wo;
    Rng rng(3);
    PhysicsWorld w(c, wo, Eigen::VectorXd::Zero(c.dof()), Vec3(1, 0, 1));
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd q = random_q(c, rng);
      w.reset(q);
      std::vector<Pose> expected;
      c.body_poses(q, expected);
      const std::vector<Pose> got = w.body_poses();
      for (int b = 1; b <= c.dof(); ++b) {
        EXPECT_LT((got[b].translation() - expected[b].translation()).norm(), 2e-6) << file << b;
        EXPECT_LT(rotation_angle(got[b].linear(), expected[b].linear()), 2e-6) << file << b;
      }
    }
  }
}

TEST(Chain, SphericalJointGroupsAreExemptFromSelfCollision) {
  const Chain c = pa10_7c();
  EXPECT_TRUE(c.collision_exempt(0, 1));   // parent and child
  EXPECT_TRUE(c.collision_exempt(1, 3));   // across S2-S3 (shoulder point)
  EXPECT_TRUE(c.collision_exempt(3, 5));   // across E1-E2 (elbow point)
  EXPECT_FALSE(c.collision_exempt(0, 2));  // S1 and S2 do not meet (0.115 m apart)
  EXPECT_FALSE(c.collision_exempt(5, 7));  // W1 and W2 do not meet (0.08 m apart)
  EXPECT_FALSE(c.collision_exempt(2, 5));
}

// --- URDFs the backend cannot use: each gives its own message -------------------------------

std::string error_of(const std::string& xml, const std::string& tip = "tip",
                     const std::string& mount = "tip") {
  try {
    Chain::from_string(xml, "bad.urdf", tip, mount);
  } catch (const ChainError& e) {
    return e.what();
  }
  return "(loaded without error)";
}

std::string arm_text() { return test::read_file(test::data_dir() + "/test_arm.urdf"); }

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE((text).find(part), std::string::npos) << "message: " << (text)

TEST(BadUrdf, MissingFile) {
  try {
    Chain::from_file("/nonexistent/arm.urdf", "tip", "tip");
    FAIL() << "loaded";
  } catch (const ChainError& e) {
    EXPECT_STREQ(e.what(), "cannot read URDF '/nonexistent/arm.urdf': No such file or directory");
  }
}

TEST(BadUrdf, XmlError) {
  const std::string m = error_of(replaced(arm_text(), "</robot>", "</robt>"));
  EXPECT_CONTAINS(m, "URDF 'bad.urdf' is not well-formed XML: line ");
  EXPECT_CONTAINS(m, "column");
}

TEST(BadUrdf, InvalidUrdf) {
  const std::string m =
      error_of(replaced(arm_text(), "<child link=\"fore\"/>", "<child link=\"nowhere\"/>"));
  EXPECT_CONTAINS(m, "URDF 'bad.urdf' is not a valid URDF: ");
  EXPECT_CONTAINS(m, "nowhere");
}

TEST(BadUrdf, UnsupportedJointType) {
  const std::string m = error_of(
      replaced(arm_text(), "name=\"J3\" type=\"revolute\"", "name=\"J3\" type=\"prismatic\""));
  EXPECT_EQ(m,
            "URDF 'bad.urdf': joint 'J3' has type prismatic; only revolute, continuous and "
            "fixed joints are supported");
}

TEST(BadUrdf, BranchingChain) {
  const std::string branch =
      "<joint name=\"J9\" type=\"revolute\"><parent link=\"upper\"/><child link=\"extra\"/>"
      "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>"
      "</joint><link name=\"extra\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" "
      "ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link></robot>";
  const std::string m = error_of(replaced(arm_text(), "</robot>", branch));
  EXPECT_CONTAINS(m, "URDF 'bad.urdf': the chain branches at link 'upper' (joints '");
  EXPECT_CONTAINS(m, "only serial chains are supported");
}

TEST(BadUrdf, NoTipLink) {
  const std::string m = error_of(arm_text(), "tool_centre");
  EXPECT_EQ(m,
            "URDF 'bad.urdf': has no link 'tool_centre' (tip_link); its links: base, turret, "
            "upper, fore, hand, tip");
}

TEST(BadUrdf, NoMountLink) {
  EXPECT_CONTAINS(error_of(arm_text(), "tip", "cam"), "has no link 'cam' (mount_link)");
}

TEST(BadUrdf, TipNotAtTheEnd) {
  EXPECT_EQ(error_of(arm_text(), "fore"),
            "URDF 'bad.urdf': tip link 'fore' is not at the end of the chain (joint 'J4' lies "
            "beyond it)");
}

TEST(BadUrdf, MeshGeometry) {
  const std::string m = error_of(
      replaced(arm_text(), "<collision><geometry><sphere radius=\"0.07\"/></geometry></collision>",
               "<collision><geometry><mesh filename=\"turret.stl\"/></geometry></collision>"));
  EXPECT_EQ(m,
            "URDF 'bad.urdf': link 'turret' has mesh collision geometry; only box, cylinder "
            "and sphere are supported");
}

TEST(BadUrdf, MovingLinkWithoutMass) {
  std::string xml = arm_text();
  const auto a = xml.find("<inertial><origin xyz=\"0 0 0.175\"/>");
  const auto b = xml.find("</inertial>", a) + std::string("</inertial>").size();
  xml.erase(a, b - a);
  EXPECT_EQ(error_of(xml),
            "URDF 'bad.urdf': link 'fore' (moved by joint 'J3') has no mass; give "
            "it an <inertial>");
}

TEST(BadUrdf, NonPositiveVelocityLimit) {
  const std::string m =
      error_of(replaced(arm_text(), "lower=\"-2.09\" upper=\"2.09\" velocity=\"1.5\"",
                        "lower=\"-2.09\" upper=\"2.09\" velocity=\"0\""));
  EXPECT_EQ(m, "URDF 'bad.urdf': joint 'J2' has velocity limit 0; it must be positive");
}

TEST(BadUrdf, NoMovingJoint) {
  const std::string xml =
      "<robot name=\"r\"><link name=\"a\"/><joint name=\"f\" type=\"fixed\"><parent link=\"a\"/>"
      "<child link=\"tip\"/></joint><link name=\"tip\"/></robot>";
  EXPECT_EQ(error_of(xml), "URDF 'bad.urdf': has no revolute or continuous joint");
}

// --- IK and trajectories -----------------------------------------------------------------

TEST(Ik, SolvesPosesNearHomeWithinTolerance) {
  const Chain c = pa10_7c();
  Eigen::VectorXd home(7);
  home << 0, -30.6586, 0, 132.4412, 0, -11.7826, 0;
  home *= kDeg;
  Ik ik(c, IkOptions{});
  Rng rng(11);
  std::normal_distribution<double> n(0, 0.15);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q = home;
    for (int j = 0; j < 7; ++j) q[j] += n(rng);
    q = q.cwiseMax(ik.lower()).cwiseMin(ik.upper());
    const Pose goal = c.tip_pose(q);
    const IkResult r = ik.solve(home, goal, home);
    ASSERT_TRUE(r.ok) << "trial " << trial << ": " << r.position_error_m * 1000 << " mm";
    const Pose got = c.tip_pose(r.q);
    EXPECT_LT((got.translation() - goal.translation()).norm(), 1e-5);
    EXPECT_LT(rotation_angle(got.linear(), goal.linear()), 2e-4);
    EXPECT_TRUE((r.q.array() >= ik.lower().array()).all());
    EXPECT_TRUE((r.q.array() <= ik.upper().array()).all());
  }
}

TEST(Ik, OutOfReachIsNotOk) {
  const Chain c = pa10_7c();
  Ik ik(c, IkOptions{});
  Pose goal = c.tip_pose(Eigen::VectorXd::Zero(7));
  goal.translation() = Vec3(2.0, 0, 0.5);
  const IkResult r = ik.solve(Eigen::VectorXd::Zero(7), goal, Eigen::VectorXd::Zero(7));
  EXPECT_FALSE(r.ok);
  EXPECT_GT(r.position_error_m, 0.5);
}

TEST(JointTrajectory, PassesItsWaypointsWithinVelocityLimitsAndEndsExactly) {
  Eigen::VectorXd q0(3), q1(3), q2(3), vmax(3), weights(3);
  q0 << 0, 1, -1;
  q1 << 0.5, 0.8, 0;
  q2 << 0.6, 0.8, 1;
  vmax << 1, 0.5, 2;
  weights << 1, 1, 1;
  const double dt = 0.002;
  const JointTrajectory t({q0, q1, q2}, weights, vmax, 0.5, 100, dt);
  ASSERT_GT(t.steps(), 0);
  Eigen::VectorXd q, qd, prev = q0;
  double closest_to_q1 = 1e9;
  for (int k = 1; k <= t.steps(); ++k) {
    t.at(k, q, qd);
    for (int j = 0; j < 3; ++j) {
      EXPECT_LE(std::abs(qd[j]), 0.5 * vmax[j] + 1e-9) << "step " << k;
      EXPECT_LE(std::abs(q[j] - prev[j]) / dt, 0.5 * vmax[j] + 1e-9) << "step " << k;
    }
    closest_to_q1 = std::min(closest_to_q1, (q - q1).norm());
    prev = q;
  }
  EXPECT_TRUE(q.isApprox(q2, 1e-15));
  EXPECT_EQ(qd.norm(), 0);
  EXPECT_LT(closest_to_q1, 0.01);  // the path goes through the middle waypoint
  // no motion: no time
  EXPECT_EQ(JointTrajectory({q0, q0}, weights, vmax, 0.5, 100, dt).steps(), 0);
}

}  // namespace
}  // namespace calfree::bullet_pa10
