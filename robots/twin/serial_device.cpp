#include <calfree/twin/serial_device.hpp>

#include <spdlog/spdlog.h>

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>

namespace calfree::twin {

using namespace calfree::serial;

namespace {

constexpr std::size_t kCacheSize = 64;

std::string clip(std::string s) {
  if (s.size() > kMaxText) s.resize(kMaxText);
  return s;
}

}  // namespace

SerialDevice::SerialDevice(Robot& robot, int fd, DeviceOptions options)
    : robot_(robot),
      fd_(fd),
      opt_(std::move(options)),
      rng_(opt_.seed),
      last_tick_(std::chrono::steady_clock::now()) {
  opt_.name = clip(opt_.name);
}

SerialDevice::~SerialDevice() {
  stop();
  hang_up();
}

void SerialDevice::start() {
  if (thread_.joinable()) return;
  thread_ = std::jthread([this](std::stop_token st) {
    while (!st.stop_requested() && serve_for(0.05)) {
    }
  });
}

void SerialDevice::stop() {
  if (!thread_.joinable()) return;
  thread_.request_stop();
  thread_.join();
}

SerialDevice::Counters SerialDevice::counters() const {
  std::lock_guard lock(counters_mu_);
  return counters_;
}

void SerialDevice::hang_up() {
  const int fd = fd_.exchange(-1);
  if (fd >= 0) ::close(fd);
}

void SerialDevice::tick_time() {
  const auto now = std::chrono::steady_clock::now();
  double dt = std::chrono::duration<double>(now - last_tick_).count();
  last_tick_ = now;
  if (!opt_.realtime || dt <= 0) return;
  dt = std::min(dt, opt_.max_step_s);
  std::lock_guard lock(robot_mu_);
  robot_.advance(dt);
}

bool SerialDevice::serve_for(double timeout_s) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + std::chrono::duration<double>(timeout_s);
  std::uint8_t buf[512];
  for (;;) {
    const int fd = fd_.load();
    if (fd < 0) return false;
    const double left = std::chrono::duration<double>(deadline - clock::now()).count();
    if (left <= 0) return true;
    // wake at least every 10 ms so robot time follows the wall clock
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, std::max(1, std::min(10, static_cast<int>(left * 1000))));
    if (r < 0 && errno != EINTR) {
      hang_up();
      return false;
    }
    if (r > 0) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n > 0) {
        parser_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)));
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        hang_up();  // the host side is gone (EIO on a pty master once the slave closed)
        return false;
      }
    }
    while (auto e = parser_.next()) {
      if (e->kind == FrameParser::Event::Kind::Frame) {
        {
          std::lock_guard lock(counters_mu_);
          ++counters_.frames;
        }
        handle(e->frame);
        if (fd_.load() < 0) return false;
      } else if (e->kind != FrameParser::Event::Kind::Garbage) {
        std::lock_guard lock(counters_mu_);
        ++counters_.bad_frames;  // the host's timeout recovers; nothing to answer
      }
    }
    tick_time();
  }
}

void SerialDevice::write_bytes(std::span<const std::uint8_t> b) {
  std::size_t done = 0;
  while (done < b.size()) {
    const int fd = fd_.load();
    if (fd < 0) return;
    const ssize_t n = ::write(fd, b.data() + done, b.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, 1000) <= 0) return;  // host not reading: the reply is lost
    } else {
      hang_up();
      return;
    }
  }
}

void SerialDevice::send_raw(const Frame& f) {
  if (opt_.faults.delay_s > 0)
    std::this_thread::sleep_for(std::chrono::duration<double>(opt_.faults.delay_s));
  write_bytes(encode(f));
}

void SerialDevice::send_final(const Frame& f) {
  const DeviceFaults& F = opt_.faults;
  std::uint64_t n;
  {
    std::lock_guard lock(counters_mu_);
    n = ++counters_.final_replies;
  }
  if (F.garbage_every && n % static_cast<std::uint64_t>(F.garbage_every) == 0) {
    std::vector<std::uint8_t> noise(16);
    for (auto& b : noise) {
      b = static_cast<std::uint8_t>(rng_());
      if (b == kStartByte) b = 0x5A;  // noise that never looks like a frame start
    }
    write_bytes(noise);
    std::lock_guard lock(counters_mu_);
    ++counters_.noisy;
  }
  if (F.drop_every && n % static_cast<std::uint64_t>(F.drop_every) == 0) {
    std::lock_guard lock(counters_mu_);
    ++counters_.dropped;
    return;
  }
  std::vector<std::uint8_t> bytes = encode(f);
  if (F.corrupt_every && n % static_cast<std::uint64_t>(F.corrupt_every) == 0) {
    // any byte after the length: seq, type, payload or CRC
    const std::size_t i = 2 + (n * 7) % (bytes.size() - 2);
    bytes[i] ^= static_cast<std::uint8_t>(1u << (n % 8));
    std::lock_guard lock(counters_mu_);
    ++counters_.corrupted;
  }
  if (F.delay_s > 0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(F.delay_s));
    std::lock_guard lock(counters_mu_);
    ++counters_.delayed;
  }
  write_bytes(bytes);
}

const Frame* SerialDevice::cached(std::uint16_t seq) const {
  for (const auto& [s, f] : cache_)
    if (s == seq) return &f;
  return nullptr;
}

Frame SerialDevice::fault_reply(std::uint16_t seq, FaultCode code, const std::string& text) {
  FaultPayload p;
  p.code = code;
  {
    std::lock_guard lock(robot_mu_);
    p.tip_mm = robot_.state().tip_mm;
  }
  p.text = clip(text);
  return make_frame(MsgType::Fault, seq, p);
}

void SerialDevice::handle(const Frame& f) {
  if (stalled_) return;
  auto error = [&](ErrorCode code, const std::string& text = {}) {
    ErrorPayload p;
    p.code = code;
    {
      std::lock_guard lock(robot_mu_);
      p.tip_mm = robot_.state().tip_mm;
    }
    p.text = clip(text);
    return make_frame(MsgType::Error, f.seq, p);
  };

  if (f.type == MsgType::Hello) {
    const auto h = parse_hello(f.payload);
    if (!h) return send_raw(error(ErrorCode::BadPayload));
    if (h->version != kProtocolVersion) return send_raw(error(ErrorCode::VersionMismatch));
    // a new session: the host starts its sequence numbers afresh
    session_ = true;
    cache_.clear();
    HelloAckPayload ack;
    ack.name = opt_.name;
    {
      std::lock_guard lock(robot_mu_);
      ack.joints = static_cast<std::uint8_t>(
          std::min<std::size_t>(robot_.state().joints.size(), kMaxJoints));
    }
    return send_raw(make_frame(MsgType::HelloAck, f.seq, ack));
  }
  if (!session_) return send_final(error(ErrorCode::NoSession));

  switch (f.type) {
    case MsgType::MoveRel:
    case MsgType::MoveAbs:
    case MsgType::Home:
      return handle_motion(f);
    case MsgType::GetPosition: {
      if (!f.payload.empty()) return send_final(error(ErrorCode::BadPayload));
      PositionPayload p;
      {
        std::lock_guard lock(robot_mu_);
        const RobotState s = robot_.state();
        p.tip_mm = s.tip_mm;
        p.moving = s.moving;
        p.joints = s.joints;
        if (p.joints.size() > kMaxJoints) p.joints.resize(kMaxJoints);
      }
      p.faulted = fault_latched_;
      return send_final(make_frame(MsgType::Position, f.seq, p));
    }
    case MsgType::GetStatus: {
      const auto q = parse_status_query(f.payload);
      if (!q) return send_final(error(ErrorCode::BadPayload));
      StatusPayload s;
      s.seq = q->seq;
      s.faulted = fault_latched_;
      {
        std::lock_guard lock(robot_mu_);
        s.moving = robot_.state().moving;
      }
      if (const Frame* c = cached(q->seq)) {
        s.state = CommandState::Finished;
        s.reply = *c;
      }
      return send_final(make_frame(MsgType::Status, f.seq, s));
    }
    case MsgType::Stop: {
      DonePayload d;
      {
        std::lock_guard lock(robot_mu_);
        robot_.stop();
        d.tip_mm = d.commanded_mm = robot_.state().tip_mm;
      }
      return send_final(make_frame(MsgType::Done, f.seq, d));
    }
    default:
      return send_final(error(ErrorCode::UnknownType));
  }
}

void SerialDevice::handle_motion(const Frame& f) {
  if (const Frame* c = cached(f.seq)) {
    // a retransmission: answer again, never move again
    {
      std::lock_guard lock(counters_mu_);
      ++counters_.retransmits_served;
    }
    return send_final(*c);
  }
  std::uint64_t n;
  {
    std::lock_guard lock(counters_mu_);
    n = ++counters_.motion_commands;
  }
  const DeviceFaults& F = opt_.faults;
  if (F.stall_after && n > static_cast<std::uint64_t>(F.stall_after)) {
    stalled_ = true;
    return;
  }
  if (F.fault_after && n > static_cast<std::uint64_t>(F.fault_after) && !fault_latched_) {
    fault_latched_ = true;
    fault_text_ = "injected drive fault";
    std::lock_guard lock(robot_mu_);
    robot_.stop();
  }
  Frame reply;
  if (fault_latched_) {
    reply = fault_reply(f.seq, FaultCode::Drive, fault_text_);
  } else {
    if (opt_.ack_motion) send_raw(make_frame(MsgType::Busy, f.seq));
    if (F.disconnect_after && n > static_cast<std::uint64_t>(F.disconnect_after)) {
      // the line dies while the arm moves: it stops where it is, no reply ever comes
      {
        std::lock_guard lock(robot_mu_);
        robot_.stop();
      }
      return hang_up();
    }
    reply = execute_motion(f);
  }
  cache_.emplace_back(f.seq, reply);
  if (cache_.size() > kCacheSize) cache_.pop_front();
  send_final(reply);
}

Frame SerialDevice::execute_motion(const Frame& f) {
  auto error = [&](ErrorCode code, const Vec3& tip, const std::string& text) {
    return make_frame(MsgType::Error, f.seq, ErrorPayload{code, tip, clip(text)});
  };
  std::optional<MovePayload> m;
  if (f.type != MsgType::Home) {
    m = parse_move(f.payload);
    if (!m || (f.type == MsgType::MoveRel && m->mode == MoveMode::Stream)) {
      std::lock_guard lock(robot_mu_);
      return error(ErrorCode::BadPayload, robot_.state().tip_mm, "");
    }
  } else if (!f.payload.empty()) {
    std::lock_guard lock(robot_mu_);
    return error(ErrorCode::BadPayload, robot_.state().tip_mm, "");
  }
  {
    std::lock_guard lock(counters_mu_);
    ++counters_.executed_moves;
  }
  MoveResult r;
  {
    std::lock_guard lock(robot_mu_);
    if (f.type == MsgType::Home) {
      r = robot_.home();
      if (opt_.after_home) {
        try {
          opt_.after_home(r);
        } catch (const std::exception& e) {
          spdlog::error("twin: after home: {}", e.what());  // the device keeps serving
        }
      }
    } else if (f.type == MsgType::MoveRel) {
      r = robot_.move_by(m->mm);
    } else if (m->mode == MoveMode::Stream) {
      robot_.set_goal(m->mm);
      DonePayload d{robot_.state().tip_mm, m->mm, DoneResult::Accepted};
      return make_frame(MsgType::Done, f.seq, d);
    } else {
      r = robot_.move_by(m->mm - robot_.state().tip_mm);
    }
  }
  if (opt_.after_motion) opt_.after_motion();
  switch (r.status) {
    case MoveStatus::Reached:
    case MoveStatus::Clamped: {
      DonePayload d{r.tip_mm, r.commanded_mm,
                    r.status == MoveStatus::Clamped ? DoneResult::Clamped : DoneResult::Reached};
      return make_frame(MsgType::Done, f.seq, d);
    }
    case MoveStatus::Unreachable:
      return error(ErrorCode::Unreachable, r.tip_mm, r.message);
    case MoveStatus::Collision:
      return error(ErrorCode::Collision, r.tip_mm, r.message);
    case MoveStatus::Timeout:
      return error(ErrorCode::MoveTimeout, r.tip_mm, r.message);
    case MoveStatus::Fault:
      break;
  }
  fault_latched_ = true;
  fault_text_ = r.message.empty() ? std::string("robot fault") : r.message;
  return fault_reply(f.seq, FaultCode::Robot, fault_text_);
}

}  // namespace calfree::twin
