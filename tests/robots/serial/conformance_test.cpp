// The real driver against MinimalDevice, a device written from docs/serial-protocol.md alone,
// over a real pseudo-terminal: what the document promises is what the driver relies on.
#include "minimal_device.hpp"

#include <calfree/serial/serial_robot.hpp>
#include <calfree/twin/pty.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>

namespace calfree::test {
namespace {

using serial::SerialRobot;

const Vec3 kHomeMm{450, 0, 600};

Vec3 mm(const MinimalDevice::Um& p) { return Vec3(p[0], p[1], p[2]) / 1000.0; }

void expect_near(const Vec3& a, const Vec3& b) {
  EXPECT_LT((a - b).norm(), 1e-6) << a.transpose() << " vs " << b.transpose();
}

struct Line {
  twin::PtyLink link;
  MinimalDevice device{link.release_master()};
  SerialRobot open(double move_timeout_s = 2) {
    SerialRobot::Options o;
    o.port = link.path();
    o.timeout_s = 0.1;
    o.move_timeout_s = move_timeout_s;
    return SerialRobot(o);
  }
};

TEST(Conformance, HandshakeAndPosition) {
  Line line;
  SerialRobot robot = line.open();
  EXPECT_EQ(robot.device_name(), "minimal device");
  const RobotState s = robot.state();
  expect_near(s.tip_mm, kHomeMm);
  EXPECT_TRUE(s.joints.empty());
  EXPECT_TRUE(s.fault.empty());
  EXPECT_EQ(line.device.counts().types, (std::vector<std::uint8_t>{0x01, 0x04, 0x04}));
}

TEST(Conformance, RelativeHomeAndStreamedMovesAndStop) {
  Line line;
  SerialRobot robot = line.open();
  MoveResult r = robot.move_by(Vec3(10, -5, 2.5));
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(r.tip_mm, kHomeMm + Vec3(10, -5, 2.5));
  expect_near(mm(line.device.tip()), kHomeMm + Vec3(10, -5, 2.5));
  r = robot.home();
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(r.tip_mm, kHomeMm);
  expect_near(r.commanded_mm, kHomeMm);
  // streamed goals (absolute, accepted at once, never waited for), then a relative move that
  // starts from where the arm really is: the driver asks get_position first
  for (double x : {500.0, 510.0, 520.0}) robot.set_goal(Vec3(x, 10, 650));
  robot.advance(0.05);
  expect_near(mm(line.device.tip()), Vec3(520, 10, 650));
  r = robot.move_by(Vec3(0, 10, 0));
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(mm(line.device.tip()), Vec3(520, 20, 650));
  const auto types = line.device.counts().types;
  ASSERT_GE(types.size(), 2u);
  EXPECT_EQ(types[types.size() - 2], 0x04);  // get_position before the move_rel
  EXPECT_EQ(types.back(), 0x02);
  robot.stop();
  EXPECT_EQ(line.device.counts().stops, 1);
  EXPECT_TRUE(robot.state().fault.empty());
  EXPECT_EQ(line.device.counts().moves, 6);
}

TEST(Conformance, MoveInProgressIsWaitedFor) {
  Line line;
  SerialRobot robot = line.open();
  line.device.set({.move_time_s = 0.45});
  const auto t0 = std::chrono::steady_clock::now();
  const MoveResult r = robot.move_by(Vec3(0, 0, 20));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(r.tip_mm, kHomeMm + Vec3(0, 0, 20));
  EXPECT_GE(took, 0.45);
  EXPECT_GE(line.device.counts().in_progress, 2);  // asked every timeout_s, told "in progress"
  EXPECT_EQ(robot.link_stats().retransmits, 0u);
  EXPECT_EQ(line.device.counts().moves, 1);
}

TEST(Conformance, LostFinalReplyIsRecoveredByStatusAndMovesOnce) {
  Line line;
  SerialRobot robot = line.open();
  line.device.set({.drop_final = true});
  const MoveResult r = robot.move_by(Vec3(7, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(r.tip_mm, kHomeMm + Vec3(7, 0, 0));
  expect_near(mm(line.device.tip()), kHomeMm + Vec3(7, 0, 0));
  EXPECT_EQ(line.device.counts().moves, 1);
  EXPECT_GE(robot.link_stats().status_queries, 1u);
  EXPECT_EQ(robot.link_stats().retransmits, 0u);
}

TEST(Conformance, ResentRunningMoveRunsOnce) {
  // the first copy reaches the device late, after the driver was told "unknown" and resent it
  Line line;
  SerialRobot robot = line.open();
  line.device.set({.move_time_s = 0.3, .arrives_late_s = 0.15});
  const MoveResult r = robot.move_by(Vec3(0, 12, 0));
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(mm(line.device.tip()), kHomeMm + Vec3(0, 12, 0));
  EXPECT_EQ(line.device.counts().moves, 1);
  EXPECT_EQ(line.device.counts().copies_busy, 1);
  EXPECT_GE(robot.link_stats().retransmits, 1u);
}

TEST(Conformance, FaultDuringAMoveEndsItAndNoMoveFollows) {
  Line line;
  SerialRobot robot = line.open();
  line.device.set({.move_time_s = 0.5, .fault_after_s = 0.15});
  const MoveResult r = robot.move_by(Vec3(30, 0, 0));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("device fault: drive fault"), std::string::npos) << r.message;
  expect_near(mm(line.device.tip()), kHomeMm);  // stopped before it got anywhere
  EXPECT_EQ(line.device.counts().stops, 1);     // the driver's own stop
  EXPECT_EQ(robot.move_by(Vec3(1, 0, 0)).status, MoveStatus::Fault);
  EXPECT_NE(robot.state().fault.find("drive fault"), std::string::npos);
  const auto types = line.device.counts().types;
  EXPECT_EQ(std::count(types.begin(), types.end(), 0x02), 1);  // the refused move never sent
}

TEST(Conformance, StopEndsARunningMoveWithItsFinalReply) {
  // the move outlasts the driver's move_timeout_s: the driver faults and sends stop
  Line line;
  SerialRobot robot = line.open(0.3);
  line.device.set({.move_time_s = 5});
  const MoveResult r = robot.move_by(Vec3(0, 0, -40));
  EXPECT_EQ(r.status, MoveStatus::Fault);
  EXPECT_NE(r.message.find("move_timeout_s"), std::string::npos) << r.message;
  EXPECT_EQ(line.device.counts().stops, 1);
  // the move (#3: hello #1, get_position #2) ended where it stopped: done, result 1
  const auto reply = line.device.cached(3);
  ASSERT_TRUE(reply);
  EXPECT_EQ((*reply)[0], 0x82);
  EXPECT_EQ(reply->back(), 1);
  expect_near(mm(line.device.tip()), kHomeMm);
  EXPECT_EQ(line.device.counts().moves, 0);
}

TEST(Conformance, ReplyWithAWrongSequenceNumberIsDropped) {
  Line line;
  SerialRobot robot = line.open();
  line.device.set({.wrong_seq_first = true});
  const MoveResult r = robot.move_by(Vec3(-3, 4, 0));
  EXPECT_EQ(r.status, MoveStatus::Reached) << r.message;
  expect_near(r.tip_mm, kHomeMm + Vec3(-3, 4, 0));  // not the stray reply's (0, 0, 0)
  EXPECT_GE(robot.link_stats().stale_replies, 1u);
  EXPECT_EQ(line.device.counts().moves, 1);
}

}  // namespace
}  // namespace calfree::test
