#include <calfree/serial/serial_robot.hpp>

#include <spdlog/spdlog.h>

#include <stdexcept>
#include <thread>

namespace calfree::serial {
namespace {

double seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

std::chrono::steady_clock::duration span_s(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

bool is_reply(MsgType t) { return static_cast<std::uint8_t>(t) >= 0x80; }

std::string fault_text(const Frame& f) {
  const auto p = parse_fault(f.payload);
  if (!p) return "device fault (malformed fault reply)";
  std::string s = std::string("device fault: ") + to_string(p->code);
  if (!p->text.empty()) s += ": " + p->text;
  return s;
}

// load<Options>, then the checks across keys (the schema holds each key's range)
SerialRobot::Options options_from(const Params& p) {
  const auto o = load<SerialRobot::Options>(p);
  if (!SerialPort::valid_baud(o.baud))
    p.fail("baud", "not a standard rate (9600, 19200, 38400, 57600, 115200, 230400, ...)");
  if ((o.workspace_min_mm.array() >= o.workspace_max_mm.array()).any())
    p.fail("workspace.max_mm", "must be above workspace.min_mm on every axis");
  if (o.move_timeout_s < o.timeout_s) p.fail("move_timeout_s", "must be at least timeout_s");
  return o;
}

}  // namespace

Fields<SerialRobot::Options> SerialRobot::Options::fields() {
  using O = Options;
  using namespace param;
  return {
      field("port", &O::port, "",
            "serial device of the arm controller (or the twin's --serial-link path)"),
      field("baud", &O::baud, "Bd", "line rate; a standard rate (pseudo-terminals ignore it)", 1200,
            4000000),
      field("timeout_s", &O::timeout_s, "s",
            "wait for a reply to one frame before asking again or resending", 0.001, 60),
      field("move_timeout_s", &O::move_timeout_s, "s",
            "longest a move or home may take until the device reports it done", 0.001, 3600),
      field("retries", &O::retries, "",
            "lost or corrupted replies tolerated per command before the link faults", 0, 100),
      field("garbage_limit_bytes", &O::garbage_limit_bytes, "bytes",
            "bytes of noise between frames tolerated before the link faults", 1, 1 << 20),
      field("workspace.min_mm", &O::workspace_min_mm, "mm",
            "lower corner of the tip box; moves are clamped to it before they are sent"),
      field("workspace.max_mm", &O::workspace_max_mm, "mm",
            "upper corner of the tip box; moves are clamped to it before they are sent"),
  };
}

// options_from's checks, without opening the port (calfree check)
void SerialRobot::validate(const Params& p) { options_from(p); }

SerialRobot::SerialRobot(const Params& p) : SerialRobot(options_from(p)) {}

SerialRobot::SerialRobot(const Options& o) : opt_(o), start_(Clock::now()) {
  if ((opt_.workspace_min_mm.array() >= opt_.workspace_max_mm.array()).any())
    throw std::invalid_argument("serial: workspace.max_mm must be above workspace.min_mm");
  port_ = std::make_unique<SerialPort>(opt_.port, opt_.baud);
  port_->discard_input();
  handshake();
  if (!refresh_tip())
    throw BackendError("serial: " + opt_.port + ": " +
                       (fault_.empty() ? std::string("no position from the device") : fault_));
}

SerialRobot::~SerialRobot() = default;

void SerialRobot::handshake() {
  const Outcome o = transact(MsgType::Hello, encode_payload(HelloPayload{}), false);
  if (!o.ok) throw BackendError("serial: no handshake with " + opt_.port + ": " + o.error);
  if (o.reply.type == MsgType::Error) {
    const auto e = parse_error(o.reply.payload);
    throw BackendError("serial: device on " + opt_.port + " refused the handshake: " +
                       (e ? to_string(e->code) : "malformed error reply"));
  }
  if (o.reply.type == MsgType::Fault)
    throw BackendError("serial: device on " + opt_.port + ": " + fault_text(o.reply));
  const auto ack = parse_hello_ack(o.reply.payload);
  if (o.reply.type != MsgType::HelloAck || !ack)
    throw BackendError("serial: device on " + opt_.port + " sent a malformed handshake reply");
  if (ack->version != kProtocolVersion)
    throw BackendError("serial: device on " + opt_.port + " speaks protocol version " +
                       std::to_string(ack->version) + ", this driver " +
                       std::to_string(kProtocolVersion));
  device_name_ = ack->name;
  spdlog::info("serial: connected to '{}' on {} (protocol {})", device_name_, opt_.port,
               ack->version);
}

std::uint16_t SerialRobot::next_seq() {
  if (++seq_ == 0) seq_ = 1;  // 0 is never used: it reads as "no command"
  return seq_;
}

bool SerialRobot::send(const Frame& f) {
  return port_->write(encode(f), std::max(opt_.timeout_s, 0.1));
}

SerialRobot::LinkEvent SerialRobot::wait_event(Clock::time_point deadline) {
  for (;;) {
    if (auto e = parser_.next()) {
      LinkEvent ev;
      ev.bytes = e->bytes;
      switch (e->kind) {
        case FrameParser::Event::Kind::Frame:
          ev.kind = LinkEvent::Kind::Frame;
          ev.frame = std::move(e->frame);
          break;
        case FrameParser::Event::Kind::Garbage:
          ev.kind = LinkEvent::Kind::Garbage;
          break;
        default:
          ev.kind = LinkEvent::Kind::Corrupt;
          break;
      }
      return ev;
    }
    const double left = seconds(deadline - Clock::now());
    if (left <= 0) {
      // a frame that stopped halfway will not be finished: drop it
      if (auto t = parser_.flush()) return {LinkEvent::Kind::Corrupt, {}, t->bytes};
      return {LinkEvent::Kind::Timeout, {}, 0};
    }
    rx_.clear();
    const auto r = port_->read(rx_, left);
    if (r == SerialPort::ReadResult::Closed && rx_.empty()) return {LinkEvent::Kind::Closed, {}, 0};
    if (!rx_.empty()) parser_.feed(rx_);
  }
}

SerialRobot::Outcome SerialRobot::transact(MsgType type, std::vector<std::uint8_t> payload,
                                           bool motion) {
  const Frame cmd{type, next_seq(), std::move(payload)};
  ++stats_.commands;
  const char* name = to_string(type);
  auto fail = [&](std::string why) { return Outcome{false, {}, std::move(why)}; };
  if (!send(cmd)) return fail(std::string("line lost while sending ") + name);

  const auto sent = Clock::now();
  auto reply_deadline = sent + span_s(opt_.timeout_s);
  const auto final_deadline = sent + span_s(opt_.move_timeout_s);
  bool acked = false;  // a motion command was confirmed running (Busy or status InProgress)
  int attempts = 0;
  for (;;) {
    LinkEvent ev = wait_event(std::min(reply_deadline, final_deadline));
    switch (ev.kind) {
      case LinkEvent::Kind::Frame:
        garbage_run_ = 0;
        if (ev.frame.type == MsgType::Fault) return Outcome{true, std::move(ev.frame), {}};
        if (ev.frame.seq != cmd.seq || !is_reply(ev.frame.type)) {
          ++stats_.stale_replies;
          continue;
        }
        if (ev.frame.type == MsgType::Busy) {
          acked = true;
          reply_deadline = Clock::now() + span_s(opt_.timeout_s);  // first check of the move
          continue;
        }
        return Outcome{true, std::move(ev.frame), {}};
      case LinkEvent::Kind::Garbage:
        stats_.garbage_bytes += ev.bytes;
        garbage_run_ += ev.bytes;
        if (garbage_run_ > opt_.garbage_limit_bytes)
          return fail("garbage on the line: " + std::to_string(garbage_run_) +
                      " bytes without a valid frame");
        continue;
      case LinkEvent::Kind::Closed:
        return fail(std::string("line lost waiting for ") + name);
      case LinkEvent::Kind::Timeout:
        if (Clock::now() >= final_deadline)
          return fail(std::string(name) + " not done within move_timeout_s = " +
                      std::to_string(opt_.move_timeout_s) + " s");
        if (!acked) ++stats_.timeouts;
        break;
      case LinkEvent::Kind::Corrupt:
        ++stats_.corrupt_frames;
        break;
    }
    // the reply was lost or corrupted, or a running move is due for a check: recover
    // without ever executing the command twice. A check of a move the device confirmed
    // running costs no attempt: the device is alive.
    const bool check_only = acked && ev.kind == LinkEvent::Kind::Timeout;
    if (!check_only && ++attempts > opt_.retries)
      return fail(std::string("no valid reply to ") + name + " after " + std::to_string(attempts) +
                  " attempts (" + std::to_string(stats_.timeouts) + " timeouts, " +
                  std::to_string(stats_.corrupt_frames) + " corrupted frames)");
    if (motion) {
      // ask what became of it: running, finished (with its reply), or never received
      ++stats_.status_queries;
      if (!check_only)
        spdlog::warn("serial: reply to {} #{} lost; asking the device", name, cmd.seq);
      const Outcome st = transact(MsgType::GetStatus, encode_payload(StatusQuery{cmd.seq}), false);
      if (!st.ok || st.reply.type == MsgType::Fault) return st;
      const auto s = parse_status(st.reply.payload);
      if (st.reply.type != MsgType::Status || !s || s->seq != cmd.seq)
        return fail(std::string("malformed status reply while recovering ") + name);
      if (s->state == CommandState::Finished) return Outcome{true, *s->reply, {}};
      if (s->state == CommandState::InProgress) {
        acked = true;
        reply_deadline = Clock::now() + span_s(opt_.timeout_s);  // next check
        continue;
      }
      // Unknown: the command never arrived; sending it again is safe (same seq)
    }
    ++stats_.retransmits;
    if (!send(cmd)) return fail(std::string("line lost while resending ") + name);
    reply_deadline = Clock::now() + span_s(opt_.timeout_s);
  }
}

void SerialRobot::enter_fault(const std::string& why) {
  if (!fault_.empty()) return;
  fault_ = why;
  moving_ = false;
  spdlog::error("serial: {}: {}; arm stopped, no further moves", opt_.port, why);
  if (port_->closed()) return;
  // best effort: one stop frame and a short wait for its reply; nothing more is sent after it
  const Frame stop{MsgType::Stop, next_seq(), {}};
  if (!send(stop)) return;
  const auto deadline = Clock::now() + span_s(opt_.timeout_s);
  for (;;) {
    const LinkEvent ev = wait_event(deadline);
    if (ev.kind == LinkEvent::Kind::Timeout || ev.kind == LinkEvent::Kind::Closed) return;
    if (ev.kind == LinkEvent::Kind::Frame && ev.frame.seq == stop.seq) {
      if (auto d = parse_done(ev.frame.payload); d && ev.frame.type == MsgType::Done)
        tip_ = d->tip_mm;
      return;
    }
  }
}

MoveResult SerialRobot::refused() const {
  MoveResult r;
  r.status = MoveStatus::Fault;
  r.tip_mm = tip_;
  r.commanded_mm = tip_;
  r.message = "robot is faulted, move refused: " + fault_;
  return r;
}

Vec3 SerialRobot::clamp(const Vec3& p) const {
  return p.cwiseMax(opt_.workspace_min_mm).cwiseMin(opt_.workspace_max_mm);
}

bool SerialRobot::refresh_tip() {
  if (!fault_.empty()) return false;
  const Outcome o = transact(MsgType::GetPosition, {}, false);
  if (!o.ok) {
    enter_fault(o.error);
    return false;
  }
  if (o.reply.type == MsgType::Fault) {
    enter_fault(fault_text(o.reply));
    return false;
  }
  const auto p = parse_position(o.reply.payload);
  if (o.reply.type != MsgType::Position || !p) {
    enter_fault(std::string("unexpected reply to get_position: ") + to_string(o.reply.type));
    return false;
  }
  tip_ = p->tip_mm;
  joints_ = p->joints;
  moving_ = p->moving;
  tip_known_ = !p->moving;
  if (p->faulted) {
    enter_fault("device reports a latched fault");
    return false;
  }
  return true;
}

RobotState SerialRobot::do_state() {
  if (fault_.empty()) refresh_tip();
  RobotState s;
  s.tip_mm = tip_;
  s.joints = joints_;
  s.moving = moving_;
  s.time_s = seconds(Clock::now() - start_);
  s.fault = fault_;
  return s;
}

void SerialRobot::do_advance(double dt_s) {
  const auto deadline = Clock::now() + span_s(std::max(dt_s, 0.0));
  // hardware time passes by itself; watch the line meanwhile so a fault is seen at once
  for (;;) {
    if (port_->closed()) {
      std::this_thread::sleep_until(deadline);
      return;
    }
    const LinkEvent ev = wait_event(deadline);
    switch (ev.kind) {
      case LinkEvent::Kind::Timeout:
        return;
      case LinkEvent::Kind::Closed:
        enter_fault("line lost");
        break;
      case LinkEvent::Kind::Frame:
        garbage_run_ = 0;
        if (ev.frame.type == MsgType::Fault)
          enter_fault(fault_text(ev.frame));
        else
          ++stats_.stale_replies;  // acks of streamed goals
        break;
      case LinkEvent::Kind::Garbage:
        stats_.garbage_bytes += ev.bytes;
        garbage_run_ += ev.bytes;
        if (garbage_run_ > opt_.garbage_limit_bytes) enter_fault("garbage on the line");
        break;
      case LinkEvent::Kind::Corrupt:
        ++stats_.corrupt_frames;
        break;
    }
  }
}

MoveResult SerialRobot::motion(MsgType type, std::vector<std::uint8_t> payload,
                               const Vec3& commanded) {
  const Outcome o = transact(type, std::move(payload), true);
  MoveResult r;
  r.commanded_mm = commanded;
  auto fault = [&](const std::string& why) {
    enter_fault(why);
    r.status = MoveStatus::Fault;
    r.tip_mm = tip_;
    r.message = fault_;
    return r;
  };
  if (!o.ok) return fault(o.error);
  const Frame& f = o.reply;
  switch (f.type) {
    case MsgType::Done: {
      const auto d = parse_done(f.payload);
      if (!d) return fault("malformed done reply");
      tip_ = d->tip_mm;
      tip_known_ = true;
      moving_ = false;
      r.tip_mm = tip_;
      r.commanded_mm = d->commanded_mm;
      r.status = d->result == DoneResult::Clamped ? MoveStatus::Clamped : MoveStatus::Reached;
      if (r.status == MoveStatus::Clamped) r.message = "device clamped the move";
      return r;
    }
    case MsgType::Error: {
      const auto e = parse_error(f.payload);
      if (!e) return fault("malformed error reply");
      tip_ = e->tip_mm;
      r.tip_mm = tip_;
      r.message =
          std::string("device: ") + to_string(e->code) + (e->text.empty() ? "" : ": ") + e->text;
      switch (e->code) {
        case ErrorCode::Unreachable:
          r.status = MoveStatus::Unreachable;
          return r;
        case ErrorCode::Collision:
          r.status = MoveStatus::Collision;
          return r;
        case ErrorCode::MoveTimeout:
          r.status = MoveStatus::Timeout;
          return r;
        default:
          return fault(std::string("device refused ") + to_string(type) + ": " +
                       to_string(e->code));
      }
    }
    case MsgType::Fault:
      return fault(fault_text(f));
    default:
      return fault(std::string("unexpected reply to ") + to_string(type) + ": " +
                   to_string(f.type));
  }
}

MoveResult SerialRobot::do_move_by(const Vec3& delta_mm) {
  if (!fault_.empty()) return refused();
  if (!tip_known_ && !refresh_tip()) return refused();
  const Vec3 goal = clamp(tip_ + delta_mm);
  const bool clamped = (goal - (tip_ + delta_mm)).norm() > 1e-9;
  MoveResult r =
      motion(MsgType::MoveRel, encode_payload(MovePayload{goal - tip_, MoveMode::Wait}), goal);
  if (clamped && r.status == MoveStatus::Reached) {
    r.status = MoveStatus::Clamped;
    r.message = "move left the workspace box; clamped";
  }
  return r;
}

void SerialRobot::do_set_goal(const Vec3& tip_mm) {
  if (!fault_.empty()) return;  // state().fault says why
  const Frame f{MsgType::MoveAbs, next_seq(),
                encode_payload(MovePayload{clamp(tip_mm), MoveMode::Stream})};
  ++stats_.commands;
  tip_known_ = false;
  moving_ = true;
  // streamed goals are absolute and superseded by the next one: no wait, no resend
  if (!send(f)) enter_fault("line lost while sending a streamed goal");
}

MoveResult SerialRobot::do_home() {
  if (!fault_.empty()) return refused();
  return motion(MsgType::Home, {}, tip_);
}

void SerialRobot::do_stop() {
  moving_ = false;
  if (port_->closed()) return;
  if (!fault_.empty()) {
    // faulted: one more stop frame does no harm; no reply is awaited
    send(Frame{MsgType::Stop, next_seq(), {}});
    return;
  }
  const Outcome o = transact(MsgType::Stop, {}, false);
  if (!o.ok) return enter_fault(o.error);
  if (o.reply.type == MsgType::Fault) return enter_fault(fault_text(o.reply));
  if (const auto d = parse_done(o.reply.payload); d && o.reply.type == MsgType::Done) {
    tip_ = d->tip_mm;
    tip_known_ = true;
  }
}

}  // namespace calfree::serial
