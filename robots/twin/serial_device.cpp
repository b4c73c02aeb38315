#include <calfree/twin/serial_device.hpp>

#include <spdlog/spdlog.h>

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <thread>

namespace calfree::twin {

using namespace calfree::serial;

namespace {

constexpr std::size_t kCacheSize = 64;
// A frame that stops halfway is dropped after this much silence: well inside the host's reply
// timeout, so its next attempt is not read as the rest of the broken one.
constexpr auto kPartialFrameTimeout = std::chrono::milliseconds(50);
using Clock = std::chrono::steady_clock;

Clock::duration span_s(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

std::string clip(std::string s) {
  if (s.size() > kMaxText) s.resize(kMaxText);
  return s;
}

}  // namespace

SerialDevice::SerialDevice(Robot& robot, int fd, DeviceOptions options)
    : robot_(robot),
      fd_(fd),
      opt_(std::move(options)),
      last_rx_(Clock::now()),
      rng_(opt_.seed),
      last_tick_(Clock::now()) {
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
  // after_motion may use what its owner destroys next (the twin's camera server)
  if (running_ && running_->settled.valid()) running_->settled.wait();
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
  const auto deadline = Clock::now() + span_s(timeout_s);
  std::uint8_t buf[512];
  for (;;) {
    const int fd = fd_.load();
    if (fd < 0) return false;
    const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (left <= 0) return true;
    // wake at least every 10 ms so robot time follows the wall clock, every 1 ms while a move
    // or a reply is waiting for its time
    const int wake_ms = running_ || !outbox_.empty() ? 1 : 10;
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, std::max(1, std::min(wake_ms, static_cast<int>(left * 1000))));
    if (r < 0 && errno != EINTR) {
      hang_up();
      return false;
    }
    if (r > 0) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n > 0) {
        parser_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)));
        last_rx_ = Clock::now();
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
    if (parser_.buffered() > 0 && Clock::now() - last_rx_ > kPartialFrameTimeout) {
      parser_.flush();
      std::lock_guard lock(counters_mu_);
      ++counters_.bad_frames;
    }
    tick_time();
    tick_running();
    flush_out(false);
  }
}

void SerialDevice::write_all(std::span<const std::uint8_t> b) {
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

void SerialDevice::write_bytes(std::span<const std::uint8_t> b) {
  if (opt_.baud <= 0) return write_all(b);
  // a UART: 10 bits a byte (start, 8 data, stop)
  const auto byte_time = span_s(10.0 / opt_.baud);
  for (std::size_t i = 0; i < b.size() && fd_.load() >= 0; ++i) {
    write_all(b.subspan(i, 1));
    std::this_thread::sleep_for(byte_time);
  }
}

void SerialDevice::queue_bytes(std::vector<std::uint8_t> b) {
  // the same hold for every reply keeps them in order
  const double hold_s = opt_.latency_s + opt_.faults.delay_s;
  if (hold_s <= 0 && outbox_.empty()) return write_bytes(b);
  outbox_.push_back({Clock::now() + span_s(hold_s), std::move(b)});
}

void SerialDevice::flush_out(bool all) {
  while (!outbox_.empty() && fd_.load() >= 0) {
    if (all)
      std::this_thread::sleep_until(outbox_.front().due);
    else if (Clock::now() < outbox_.front().due)
      return;
    const std::vector<std::uint8_t> b = std::move(outbox_.front().bytes);
    outbox_.pop_front();
    write_bytes(b);
  }
}

void SerialDevice::send_raw(const Frame& f) { queue_bytes(encode(f)); }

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
    queue_bytes(std::move(noise));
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
    std::lock_guard lock(counters_mu_);
    ++counters_.delayed;
  }
  queue_bytes(std::move(bytes));
}

const Frame* SerialDevice::cached(std::uint16_t seq) const {
  for (const auto& [s, f] : cache_)
    if (s == seq) return &f;
  return nullptr;
}

Vec3 SerialDevice::tip_now() {
  std::lock_guard lock(robot_mu_);
  return robot_.state().tip_mm;
}

Frame SerialDevice::fault_reply(std::uint16_t seq, FaultCode code, const std::string& text) {
  return make_frame(MsgType::Fault, seq, FaultPayload{code, tip_now(), clip(text)});
}

Frame SerialDevice::error_reply(std::uint16_t seq, ErrorCode code, const std::string& text) {
  return make_frame(MsgType::Error, seq, ErrorPayload{code, tip_now(), clip(text)});
}

void SerialDevice::handle(const Frame& f) {
  if (stalled_) return;
  auto error = [&](ErrorCode code) { return error_reply(f.seq, code, {}); };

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
        p.moving = s.moving || running_;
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
        s.moving = robot_.state().moving || running_;
      }
      if (const Frame* c = cached(q->seq)) {
        s.state = CommandState::Finished;
        s.reply = *c;
      } else if (running_ && running_->seq == q->seq) {
        s.state = CommandState::InProgress;
      }
      return send_final(make_frame(MsgType::Status, f.seq, s));
    }
    case MsgType::Stop: {
      // the payload is not checked: a stop always stops
      DonePayload d;
      {
        std::lock_guard lock(robot_mu_);
        robot_.stop();
        d.tip_mm = d.commanded_mm = robot_.state().tip_mm;
      }
      if (running_) {
        // the running move ends here, cut short where the arm stopped: its final reply first
        if (running_->settled.valid()) running_->settled.wait();  // at most the camera sync
        if (running_->reply.type == MsgType::Done)
          running_->reply = make_frame(MsgType::Done, running_->seq,
                                       DonePayload{d.tip_mm, d.tip_mm, DoneResult::Clamped});
        finish_running();
      }
      return send_final(make_frame(MsgType::Done, f.seq, d));
    }
    default:
      return send_final(error(ErrorCode::UnknownType));
  }
}

void SerialDevice::handle_motion(const Frame& f) {
  const bool running_copy = running_ && running_->seq == f.seq;
  const Frame* c = cached(f.seq);
  if (c || running_copy) {
    // a retransmission: answer again, never move again
    {
      std::lock_guard lock(counters_mu_);
      ++counters_.retransmits_served;
    }
    return c ? send_final(*c) : send_raw(make_frame(MsgType::Busy, f.seq));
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
    fault_code_ = FaultCode::Drive;
    fault_text_ = "injected drive fault";
    std::lock_guard lock(robot_mu_);
    robot_.stop();
  }
  if (auto reply = start_motion(f, n)) finish_motion(f.seq, *reply);
}

std::optional<Frame> SerialDevice::start_motion(const Frame& f, std::uint64_t n) {
  // the checks, in this order (docs/serial-protocol.md): payload, latched fault, another move
  // running; a refused command gets its final reply only, no Busy
  std::optional<MovePayload> m;
  if (f.type != MsgType::Home) {
    m = parse_move(f.payload);
    if (!m || (f.type == MsgType::MoveRel && m->mode == MoveMode::Stream))
      return error_reply(f.seq, ErrorCode::BadPayload, "");
  } else if (!f.payload.empty()) {
    return error_reply(f.seq, ErrorCode::BadPayload, "");
  }
  if (fault_latched_) return fault_reply(f.seq, fault_code_, fault_text_);
  if (running_)
    return error_reply(f.seq, ErrorCode::Busy, "move #" + std::to_string(running_->seq) + " runs");
  const DeviceFaults& F = opt_.faults;
  if (F.disconnect_after && n > static_cast<std::uint64_t>(F.disconnect_after)) {
    // the line dies while the arm moves: it stops where it is, no reply ever comes
    if (opt_.ack_motion) send_raw(make_frame(MsgType::Busy, f.seq));
    {
      std::lock_guard lock(robot_mu_);
      robot_.stop();
    }
    flush_out(true);
    hang_up();
    return std::nullopt;
  }
  {
    std::lock_guard lock(counters_mu_);
    ++counters_.executed_moves;
  }
  MoveResult r;
  Vec3 from;
  {
    std::lock_guard lock(robot_mu_);
    from = robot_.state().tip_mm;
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
      // a streamed goal: accepted at once, no Busy; the arm follows it as time passes
      robot_.set_goal(m->mm);
      return make_frame(MsgType::Done, f.seq,
                        DonePayload{robot_.state().tip_mm, m->mm, DoneResult::Accepted});
    } else {
      r = robot_.move_by(m->mm - robot_.state().tip_mm);
    }
  }
  auto error = [&](ErrorCode code) {
    return make_frame(MsgType::Error, f.seq, ErrorPayload{code, r.tip_mm, clip(r.message)});
  };
  if (r.status == MoveStatus::Unreachable) return error(ErrorCode::Unreachable);  // not moved
  if (opt_.ack_motion) send_raw(make_frame(MsgType::Busy, f.seq));
  Running run;
  run.seq = f.seq;
  switch (r.status) {
    case MoveStatus::Reached:
    case MoveStatus::Clamped:
      run.reply = make_frame(
          MsgType::Done, f.seq,
          DonePayload{r.tip_mm, r.commanded_mm,
                      r.status == MoveStatus::Clamped ? DoneResult::Clamped : DoneResult::Reached});
      break;
    case MoveStatus::Collision:
      run.reply = error(ErrorCode::Collision);
      break;
    case MoveStatus::Timeout:
      run.reply = error(ErrorCode::MoveTimeout);
      break;
    default:
      // a fault ends the move at once: no hold, no camera sync
      fault_latched_ = true;
      fault_code_ = FaultCode::Robot;
      fault_text_ = r.message.empty() ? std::string("robot fault") : r.message;
      return fault_reply(f.seq, fault_code_, fault_text_);
  }
  const double travel_s =
      opt_.move_speed_mm_s > 0 ? (r.tip_mm - from).norm() / opt_.move_speed_mm_s : 0;
  run.until = Clock::now() + span_s(travel_s);
  if (opt_.after_motion) run.settled = std::async(std::launch::async, opt_.after_motion);
  running_ = std::move(run);
  tick_running();  // no wait asked for: the reply goes out now
  return std::nullopt;
}

void SerialDevice::tick_running() {
  if (!running_ || Clock::now() < running_->until) return;
  if (running_->settled.valid() &&
      running_->settled.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    return;
  finish_running();
}

void SerialDevice::finish_running() {
  const std::uint16_t seq = running_->seq;
  const Frame reply = std::move(running_->reply);
  running_.reset();
  finish_motion(seq, reply);
}

void SerialDevice::finish_motion(std::uint16_t seq, const Frame& reply) {
  cache_.emplace_back(seq, reply);
  if (cache_.size() > kCacheSize) cache_.pop_front();
  send_final(reply);
}

}  // namespace calfree::twin
