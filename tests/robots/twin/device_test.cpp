// The device side of the protocol, driven with raw frames over a pseudo-terminal: the
// exactly-once rules, status by sequence number, sessions and refusals.
#include <calfree/serial/serial_port.hpp>
#include <twin_fixture.hpp>

#include <gtest/gtest.h>

#include <chrono>

namespace calfree::twin {
namespace {

using namespace calfree::serial;
using test::kHome;
using test::Twin;

// A host speaking raw frames.
class RawHost {
 public:
  explicit RawHost(const std::string& path) : port_(path, 115200) {}
  void send(const Frame& f) { send_bytes(encode(f)); }
  void send_bytes(std::span<const std::uint8_t> b) { ASSERT_TRUE(port_.write(b, 1.0)); }
  // The next frame that is not a Busy ack (with `busy`: any frame); nullopt after `timeout_s`
  // of silence.
  std::optional<Frame> reply(double timeout_s = 1.0, bool busy = false) {
    for (;;) {
      while (auto e = parser_.next())
        if (e->kind == FrameParser::Event::Kind::Frame && (busy || e->frame.type != MsgType::Busy))
          return e->frame;
      rx_.clear();
      if (port_.read(rx_, timeout_s) != SerialPort::ReadResult::Data) return std::nullopt;
      parser_.feed(rx_);
    }
  }
  Frame call(const Frame& f) {
    send(f);
    auto r = reply();
    EXPECT_TRUE(r) << "no reply to " << to_string(f.type);
    return r.value_or(Frame{});
  }
  void hello() {
    const Frame ack = call(make_frame(MsgType::Hello, 1, HelloPayload{}));
    ASSERT_EQ(ack.type, MsgType::HelloAck);
  }

 private:
  SerialPort port_;
  FrameParser parser_;
  std::vector<std::uint8_t> rx_;
};

Frame move_rel(std::uint16_t seq, const Vec3& d) {
  return make_frame(MsgType::MoveRel, seq, MovePayload{d, MoveMode::Wait});
}

TEST(TwinDevice, HandshakeReportsVersionNameAndJoints) {
  Twin twin;
  RawHost host(twin.link.path());
  const Frame ack = host.call(make_frame(MsgType::Hello, 1, HelloPayload{}));
  ASSERT_EQ(ack.type, MsgType::HelloAck);
  EXPECT_EQ(ack.seq, 1);
  const auto p = parse_hello_ack(ack.payload);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->version, kProtocolVersion);
  EXPECT_EQ(p->name, "calfree twin");
  EXPECT_EQ(p->joints, 3);
}

TEST(TwinDevice, RefusesCommandsBeforeTheHandshakeAndOtherVersions) {
  Twin twin;
  RawHost host(twin.link.path());
  Frame r = host.call(move_rel(1, Vec3(1, 0, 0)));
  ASSERT_EQ(r.type, MsgType::Error);
  EXPECT_EQ(parse_error(r.payload)->code, ErrorCode::NoSession);
  r = host.call(make_frame(MsgType::Hello, 2, HelloPayload{99}));
  ASSERT_EQ(r.type, MsgType::Error);
  EXPECT_EQ(parse_error(r.payload)->code, ErrorCode::VersionMismatch);
  test::Twin* t = &twin;
  EXPECT_LT((t->tip() - kHome).norm(), 1e-9);  // nothing moved
}

TEST(TwinDevice, RetransmittedMoveIsAnsweredAgainButNotExecutedAgain) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  const Frame first = host.call(move_rel(5, Vec3(10, 0, 0)));
  ASSERT_EQ(first.type, MsgType::Done);
  const Frame again = host.call(move_rel(5, Vec3(10, 0, 0)));
  EXPECT_EQ(again, first);  // byte for byte the cached reply
  EXPECT_LT((twin.tip() - (kHome + Vec3(10, 0, 0))).norm(), 1e-9);
  EXPECT_EQ(twin.device.counters().executed_moves, 1u);
  EXPECT_EQ(twin.device.counters().retransmits_served, 1u);
  // a new sequence number is a new move
  ASSERT_EQ(host.call(move_rel(6, Vec3(10, 0, 0))).type, MsgType::Done);
  EXPECT_LT((twin.tip() - (kHome + Vec3(20, 0, 0))).norm(), 1e-9);
}

TEST(TwinDevice, StatusBySequenceNumberReturnsTheCachedReply) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  const Frame done = host.call(move_rel(5, Vec3(0, 0, 7)));
  Frame r = host.call(make_frame(MsgType::GetStatus, 6, StatusQuery{5}));
  ASSERT_EQ(r.type, MsgType::Status);
  auto s = parse_status(r.payload);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->seq, 5);
  EXPECT_EQ(s->state, CommandState::Finished);
  ASSERT_TRUE(s->reply);
  EXPECT_EQ(*s->reply, done);
  r = host.call(make_frame(MsgType::GetStatus, 7, StatusQuery{99}));
  s = parse_status(r.payload);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, CommandState::Unknown);
}

TEST(TwinDevice, NewSessionForgetsTheCache) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  ASSERT_EQ(host.call(move_rel(2, Vec3(1, 0, 0))).type, MsgType::Done);
  host.hello();  // a restarted driver counts from 1 again
  ASSERT_EQ(host.call(move_rel(2, Vec3(1, 0, 0))).type, MsgType::Done);
  EXPECT_EQ(twin.device.counters().executed_moves, 2u);
}

TEST(TwinDevice, BadPayloadsAndUnknownTypes) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  Frame r = host.call(Frame{MsgType::MoveRel, 3, {1, 2, 3}});
  ASSERT_EQ(r.type, MsgType::Error);
  EXPECT_EQ(parse_error(r.payload)->code, ErrorCode::BadPayload);
  r = host.call(Frame{static_cast<MsgType>(0x42), 4, {}});
  ASSERT_EQ(r.type, MsgType::Error);
  EXPECT_EQ(parse_error(r.payload)->code, ErrorCode::UnknownType);
  r = host.call(make_frame(MsgType::Done, 5));  // a reply type sent to the device
  EXPECT_EQ(parse_error(r.payload)->code, ErrorCode::UnknownType);
  EXPECT_EQ(twin.device.counters().executed_moves, 0u);
}

TEST(TwinDevice, AbsoluteMovesWaitOrStream) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  Frame r =
      host.call(make_frame(MsgType::MoveAbs, 2, MovePayload{Vec3(500, 10, 650), MoveMode::Wait}));
  ASSERT_EQ(r.type, MsgType::Done);
  EXPECT_LT((parse_done(r.payload)->tip_mm - Vec3(500, 10, 650)).norm(), 1e-9);
  r = host.call(make_frame(MsgType::MoveAbs, 3, MovePayload{Vec3(510, 10, 650), MoveMode::Stream}));
  ASSERT_EQ(r.type, MsgType::Done);
  EXPECT_EQ(parse_done(r.payload)->result, DoneResult::Accepted);
  // robot time follows the wall clock: the arm gets there by itself
  for (int i = 0; i < 100 && (twin.tip() - Vec3(510, 10, 650)).norm() > 1e-9; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_LT((twin.tip() - Vec3(510, 10, 650)).norm(), 1e-9);
  r = host.call(make_frame(MsgType::GetPosition, 4));
  ASSERT_EQ(r.type, MsgType::Position);
  EXPECT_FALSE(parse_position(r.payload)->moving);
}

TEST(TwinDevice, StalledDeviceIgnoresEverything) {
  DeviceFaults f;
  f.stall_after = 0;
  f.fault_after = 0;
  f.stall_after = 1;
  Twin twin(f);
  RawHost host(twin.link.path());
  host.hello();
  ASSERT_EQ(host.call(move_rel(2, Vec3(1, 0, 0))).type, MsgType::Done);
  host.send(move_rel(3, Vec3(1, 0, 0)));
  EXPECT_FALSE(host.reply(0.2));
  host.send(make_frame(MsgType::GetPosition, 4));
  EXPECT_FALSE(host.reply(0.2));
}

DeviceOptions timed(double move_speed_mm_s) {
  DeviceOptions o;
  o.move_speed_mm_s = move_speed_mm_s;
  return o;
}

std::optional<StatusPayload> status_of(RawHost& host, std::uint16_t seq, std::uint16_t asked) {
  return parse_status(host.call(make_frame(MsgType::GetStatus, seq, StatusQuery{asked})).payload);
}

TEST(TwinDevice, RunningMoveIsInProgressWhileTheDeviceKeepsAnswering) {
  Twin twin(timed(100));  // 20 mm: 0.2 s
  RawHost host(twin.link.path());
  host.hello();
  host.send(move_rel(5, Vec3(20, 0, 0)));
  const auto busy = host.reply(1.0, true);
  ASSERT_TRUE(busy);
  EXPECT_EQ(busy->type, MsgType::Busy);
  EXPECT_EQ(busy->seq, 5);
  auto s = status_of(host, 6, 5);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->state, CommandState::InProgress);
  EXPECT_TRUE(s->moving);
  const Frame pos = host.call(make_frame(MsgType::GetPosition, 7));
  EXPECT_TRUE(parse_position(pos.payload)->moving);
  // another move meanwhile is refused (and cached), a copy of the running one gets Busy again
  const Frame other = host.call(move_rel(8, Vec3(0, 20, 0)));
  ASSERT_EQ(other.type, MsgType::Error);
  EXPECT_EQ(parse_error(other.payload)->code, ErrorCode::Busy);
  EXPECT_EQ(host.call(move_rel(8, Vec3(0, 20, 0))), other);
  host.send(move_rel(5, Vec3(20, 0, 0)));
  const auto again = host.reply(1.0, true);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->type, MsgType::Busy);
  EXPECT_EQ(again->seq, 5);
  // then the move's final reply, once the tip could have got there
  const auto done = host.reply(1.0);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->seq, 5);
  ASSERT_EQ(done->type, MsgType::Done);
  EXPECT_LT((parse_done(done->payload)->tip_mm - (kHome + Vec3(20, 0, 0))).norm(), 1e-9);
  s = status_of(host, 9, 5);
  EXPECT_EQ(s->state, CommandState::Finished);
  EXPECT_FALSE(s->moving);
  EXPECT_EQ(twin.device.counters().executed_moves, 1u);
  EXPECT_LT((twin.tip() - (kHome + Vec3(20, 0, 0))).norm(), 1e-9);
}

TEST(TwinDevice, StopEndsTheRunningMoveAndItsFinalReplyComesFirst) {
  Twin twin(timed(10));  // 20 mm: 2 s
  RawHost host(twin.link.path());
  host.hello();
  host.send(move_rel(5, Vec3(20, 0, 0)));
  ASSERT_EQ(host.reply(1.0, true)->type, MsgType::Busy);
  host.send(make_frame(MsgType::Stop, 6));
  const auto moved = host.reply(0.5);
  ASSERT_TRUE(moved);
  EXPECT_EQ(moved->seq, 5);
  ASSERT_EQ(moved->type, MsgType::Done);
  EXPECT_EQ(parse_done(moved->payload)->result, DoneResult::Clamped);
  const auto stopped = host.reply(0.5);
  ASSERT_TRUE(stopped);
  EXPECT_EQ(stopped->seq, 6);
  ASSERT_EQ(stopped->type, MsgType::Done);
  EXPECT_EQ(parse_done(stopped->payload)->result, DoneResult::Reached);
  EXPECT_EQ(parse_done(stopped->payload)->tip_mm, parse_done(moved->payload)->tip_mm);
  EXPECT_EQ(*status_of(host, 7, 5)->reply, *moved);
}

TEST(TwinDevice, RefusedMovesGetNoBusy) {
  DeviceOptions o;
  o.faults.fault_after = 1;
  Twin twin(o);
  RawHost host(twin.link.path());
  host.hello();
  host.send(Frame{MsgType::MoveRel, 2, {1, 2, 3}});
  auto r = host.reply(1.0, true);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->type, MsgType::Error);
  host.send(move_rel(3, Vec3(1, 0, 0)));  // the 2nd motion command: faulted
  r = host.reply(1.0, true);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->type, MsgType::Fault);
  EXPECT_EQ(r->seq, 3);
  EXPECT_EQ(twin.device.counters().executed_moves, 0u);
}

TEST(TwinDevice, HalfAFrameIsDroppedAfter50MsOfSilence) {
  Twin twin;
  RawHost host(twin.link.path());
  host.hello();
  const std::vector<std::uint8_t> move = encode(move_rel(2, Vec3(1, 0, 0)));
  host.send_bytes(std::span(move).first(6));  // 6 of its 20 bytes
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // the next frame is read as itself, not as the rest of the broken one
  EXPECT_EQ(host.call(make_frame(MsgType::GetPosition, 3)).type, MsgType::Position);
  EXPECT_EQ(twin.device.counters().bad_frames, 1u);
  EXPECT_EQ(twin.device.counters().executed_moves, 0u);
}

TEST(TwinDevice, LatencyAndBaudSlowTheRepliesDown) {
  DeviceOptions o;
  o.latency_s = 0.1;
  o.baud = 9600;  // a position reply of 33 bytes: 34 ms
  Twin twin(o);
  RawHost host(twin.link.path());
  host.hello();
  const auto t0 = std::chrono::steady_clock::now();
  const Frame pos = host.call(make_frame(MsgType::GetPosition, 2));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(pos.type, MsgType::Position);
  EXPECT_GE(took, 0.1 + 0.03);
  EXPECT_LT(took, 0.5);
}

}  // namespace
}  // namespace calfree::twin
