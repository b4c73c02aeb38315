// The serial driver against the twin's SerialDevice over a real pseudo-terminal, the device
// backed by the mock robot. Fault injection on the device side makes every failure path happen.
#include <calfree/serial/serial_robot.hpp>
#include <twin_fixture.hpp>

#include <gtest/gtest.h>

namespace calfree::serial {
namespace {

using test::kHome;
using test::Twin;

SerialRobot::Options fast(const std::string& port) {
  SerialRobot::Options o;
  o.port = port;
  o.timeout_s = 0.25;  // short for fast tests, long enough for a loaded machine
  o.move_timeout_s = 2;
  o.retries = 3;
  return o;
}

void expect_near(const Vec3& a, const Vec3& b, double tol = 1e-3) {
  EXPECT_LT((a - b).norm(), tol) << a.transpose() << " vs " << b.transpose();
}

TEST(SerialDriver, HandshakeAndPosition) {
  Twin twin;
  SerialRobot robot(fast(twin.link.path()));
  EXPECT_EQ(robot.device_name(), "calfree twin");
  const RobotState s = robot.state();
  expect_near(s.tip_mm, kHome);
  EXPECT_EQ(s.joints.size(), 3u);
  EXPECT_TRUE(s.fault.empty());
}

TEST(SerialDriver, OpensThroughTheSymlink) {
  const std::string link = ::testing::TempDir() + "calfree-serial-link";
  Twin twin({}, link);
  SerialRobot robot(fast(link));
  expect_near(robot.state().tip_mm, kHome);
}

TEST(SerialDriver, RelativeMovesReachTheirGoals) {
  Twin twin;
  SerialRobot robot(fast(twin.link.path()));
  Vec3 want = kHome;
  for (const Vec3& d : {Vec3(10, -5, 3), Vec3(-0.25, 40, 0), Vec3(0, 0, -100.5)}) {
    const MoveResult r = robot.move_by(d);
    want += d;
    EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
    expect_near(r.tip_mm, want);
    expect_near(r.commanded_mm, want);
  }
  expect_near(robot.state().tip_mm, want);
  expect_near(twin.tip(), want);
  EXPECT_EQ(twin.device.counters().executed_moves, 3u);
}

TEST(SerialDriver, ClampsToTheWorkspaceBeforeSending) {
  Twin twin;
  auto o = fast(twin.link.path());
  o.workspace_max_mm = Vec3(500, 600, 1200);
  SerialRobot robot(o);
  const MoveResult r = robot.move_by(Vec3(100, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Clamped);
  expect_near(r.tip_mm, Vec3(500, 0, 600));
  expect_near(twin.tip(), Vec3(500, 0, 600));
}

TEST(SerialDriver, HomeAndStop) {
  Twin twin;
  SerialRobot robot(fast(twin.link.path()));
  ASSERT_TRUE(robot.move_by(Vec3(30, 30, 30)).ok());
  const MoveResult h = robot.home();
  EXPECT_EQ(h.status, MoveStatus::Reached) << h.message;
  expect_near(h.tip_mm, kHome);
  expect_near(h.commanded_mm, kHome);
  robot.stop();
  robot.stop();
  EXPECT_TRUE(robot.state().fault.empty());
}

TEST(SerialDriver, StreamedGoalIsFollowedAsTimePasses) {
  Twin twin;
  SerialRobot robot(fast(twin.link.path()));
  const Vec3 goal = kHome + Vec3(50, 0, 0);  // 0.1 s at the mock's 500 mm/s
  robot.set_goal(goal);
  robot.advance(0.4);
  const RobotState s = robot.state();
  expect_near(s.tip_mm, goal);
  EXPECT_FALSE(s.moving);
  // a relative move after streaming starts from where the arm really is
  EXPECT_TRUE(robot.move_by(Vec3(0, 10, 0)).ok());
  expect_near(twin.tip(), goal + Vec3(0, 10, 0));
}

TEST(SerialDriver, LostReplyIsRecoveredByAskingNotByMovingAgain) {
  // every 2nd final reply is dropped: the reply to the first move (the position query of the
  // handshake is the 1st)
  twin::DeviceFaults f;
  f.drop_every = 2;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  Vec3 want = kHome;
  for (int i = 0; i < 4; ++i) {
    const MoveResult r = robot.move_by(Vec3(5, 0, 0));
    want += Vec3(5, 0, 0);
    ASSERT_EQ(r.status, MoveStatus::Reached) << r.message;
    expect_near(r.tip_mm, want);
  }
  expect_near(twin.tip(), want);  // moved exactly four times
  EXPECT_EQ(twin.device.counters().executed_moves, 4u);
  EXPECT_GT(twin.device.counters().dropped, 0u);
  EXPECT_GT(robot.link_stats().status_queries, 0u);
}

TEST(SerialDriver, CorruptedRepliesAreRecovered) {
  twin::DeviceFaults f;
  f.corrupt_every = 2;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  Vec3 want = kHome;
  for (int i = 0; i < 5; ++i) {
    const MoveResult r = robot.move_by(Vec3(0, -3, 1));
    want += Vec3(0, -3, 1);
    ASSERT_TRUE(r.ok()) << r.message;
  }
  expect_near(robot.state().tip_mm, want);
  expect_near(twin.tip(), want);
  EXPECT_EQ(twin.device.counters().executed_moves, 5u);
  EXPECT_GT(robot.link_stats().corrupt_frames, 0u);
}

TEST(SerialDriver, CorruptionBeyondTheRetryBudgetFaults) {
  twin::DeviceFaults f;
  f.corrupt_every = 2;  // the reply to the first move is corrupted
  Twin twin(f);
  auto o = fast(twin.link.path());
  o.retries = 0;
  o.timeout_s = 1.0;  // no retry budget at all: a slow reply must not count
  SerialRobot robot(o);
  const MoveResult r = robot.move_by(Vec3(1, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("no valid reply"), std::string::npos) << r.message;
  EXPECT_FALSE(robot.state().fault.empty());
}

TEST(SerialDriver, EveryReplyCorruptedFailsAtStart) {
  twin::DeviceFaults f;
  f.corrupt_every = 1;
  Twin twin(f);
  EXPECT_THROW(SerialRobot(fast(twin.link.path())), BackendError);
}

TEST(SerialDriver, GarbageBetweenFramesIsSkipped) {
  twin::DeviceFaults f;
  f.garbage_every = 1;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(robot.move_by(Vec3(1, 1, 1)).ok());
  expect_near(twin.tip(), kHome + Vec3(3, 3, 3));
  EXPECT_GE(robot.link_stats().garbage_bytes, 16u * 3);
}

TEST(SerialDriver, GarbageBeyondTheLimitFaults) {
  twin::DeviceFaults f;
  f.garbage_every = 2;
  Twin twin(f);
  auto o = fast(twin.link.path());
  o.garbage_limit_bytes = 8;
  SerialRobot robot(o);
  const MoveResult r = robot.move_by(Vec3(1, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("garbage"), std::string::npos) << r.message;
}

TEST(SerialDriver, SlowRepliesWithinTheTimeoutAreFine) {
  twin::DeviceFaults f;
  f.delay_s = 0.03;
  Twin twin(f);
  auto o = fast(twin.link.path());
  o.timeout_s = 1.0;
  SerialRobot robot(o);
  EXPECT_EQ(robot.move_by(Vec3(2, 0, 0)).status, MoveStatus::Reached);
  EXPECT_EQ(robot.link_stats().retransmits, 0u);
}

TEST(SerialDriver, DeviceThatStopsAnsweringFaultsAndNoMoveFollows) {
  twin::DeviceFaults f;
  f.stall_after = 1;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  ASSERT_TRUE(robot.move_by(Vec3(1, 0, 0)).ok());
  const MoveResult r = robot.move_by(Vec3(1, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("no valid reply"), std::string::npos) << r.message;
  const RobotState s = robot.state();
  EXPECT_FALSE(s.fault.empty());
  const auto before = twin.device.counters().frames;
  const MoveResult again = robot.move_by(Vec3(1, 0, 0));
  EXPECT_EQ(again.status, MoveStatus::Fault);
  EXPECT_NE(again.message.find("refused"), std::string::npos);
  EXPECT_EQ(robot.home().status, MoveStatus::Fault);
  robot.set_goal(kHome);
  robot.advance(0.05);
  EXPECT_EQ(twin.device.counters().frames, before);  // nothing more was sent
}

TEST(SerialDriver, DisconnectMidMoveFaults) {
  twin::DeviceFaults f;
  f.disconnect_after = 1;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  ASSERT_TRUE(robot.move_by(Vec3(1, 0, 0)).ok());
  const MoveResult r = robot.move_by(Vec3(50, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("line lost"), std::string::npos) << r.message;
  expect_near(r.tip_mm, kHome + Vec3(1, 0, 0));  // the last position the driver knew
  EXPECT_FALSE(robot.state().fault.empty());
  robot.stop();  // safe on a dead line
  EXPECT_EQ(robot.move_by(Vec3(1, 0, 0)).status, MoveStatus::Fault);
  EXPECT_FALSE(twin.device.connected());
}

TEST(SerialDriver, DeviceFaultIsReportedAndLatched) {
  twin::DeviceFaults f;
  f.fault_after = 1;
  Twin twin(f);
  SerialRobot robot(fast(twin.link.path()));
  ASSERT_TRUE(robot.move_by(Vec3(1, 0, 0)).ok());
  const MoveResult r = robot.move_by(Vec3(1, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("drive fault"), std::string::npos) << r.message;
  EXPECT_NE(robot.state().fault.find("drive fault"), std::string::npos);
  EXPECT_EQ(robot.move_by(Vec3(1, 0, 0)).status, MoveStatus::Fault);
  EXPECT_EQ(twin.device.counters().motion_commands, 2u);  // the refused move was never sent
  expect_near(twin.tip(), kHome + Vec3(1, 0, 0));
}

TEST(SerialDriver, PluginParamsAndErrors) {
  Twin twin;
  Params p("robot");
  for (const ParamSpec& s : schema_of<SerialRobot::Parameters>())
    if (s.fallback) p.set(s.key, {*s.fallback, "default", ""});
  p.set("port", {std::string(twin.link.path()), "--set", ""});
  p.set("timeout_s", {0.1, "--set", ""});
  SerialRobot robot(p);
  EXPECT_EQ(robot.options().baud, 115200);
  EXPECT_TRUE(robot.move_by(Vec3(1, 2, 3)).ok());

  Params bad = p;
  bad.set("baud", {std::int64_t{12345}, "hw.yaml:3:9", ""});
  EXPECT_THROW(SerialRobot{bad}, ConfigError);
  Params nowhere = p;
  nowhere.set("port", {std::string("/nonexistent/tty"), "--set", ""});
  EXPECT_THROW(SerialRobot{nowhere}, BackendError);
  EXPECT_THROW(robot.move_by(Vec3(NAN, 0, 0)), std::invalid_argument);
}

}  // namespace
}  // namespace calfree::serial
