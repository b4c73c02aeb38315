#include "minimal_device.hpp"

#include <poll.h>
#include <unistd.h>

#include <string>

namespace calfree::test {
namespace {

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor
std::uint16_t crc(const std::uint8_t* b, std::size_t n) {
  std::uint16_t c = 0xFFFF;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= static_cast<std::uint16_t>(b[i] << 8);
    for (int k = 0; k < 8; ++k)
      c = static_cast<std::uint16_t>(c & 0x8000 ? (c << 1) ^ 0x1021 : c << 1);
  }
  return c;
}

void put_i32(std::vector<std::uint8_t>& b, std::int32_t v) {
  for (int i = 0; i < 4; ++i)
    b.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * i)));
}

std::int32_t get_i32(const std::vector<std::uint8_t>& b, std::size_t at) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(b[at + i]) << (8 * i);
  return static_cast<std::int32_t>(u);
}

void put_um(std::vector<std::uint8_t>& b, const MinimalDevice::Um& p) {
  for (std::int32_t v : p) put_i32(b, v);
}

std::vector<std::uint8_t> done(const MinimalDevice::Um& tip, const MinimalDevice::Um& goal,
                               std::uint8_t result) {
  std::vector<std::uint8_t> b;
  put_um(b, tip);
  put_um(b, goal);
  b.push_back(result);
  return b;
}

}  // namespace

MinimalDevice::MinimalDevice(int fd) : fd_(fd), last_rx_(Clock::now()) {
  thread_ = std::thread([this] { serve(); });
}

MinimalDevice::~MinimalDevice() {
  quit_ = true;
  thread_.join();
  ::close(fd_);
}

void MinimalDevice::set(const Knobs& k) {
  std::lock_guard lock(mu_);
  knobs_ = k;
}

MinimalDevice::Um MinimalDevice::tip() {
  std::lock_guard lock(mu_);
  return tip_;
}

MinimalDevice::Counts MinimalDevice::counts() {
  std::lock_guard lock(mu_);
  return counts_;
}

std::optional<std::vector<std::uint8_t>> MinimalDevice::cached(std::uint16_t seq) {
  std::lock_guard lock(mu_);
  for (const auto& [s, r] : cache_)
    if (s == seq) return r;
  return std::nullopt;
}

void MinimalDevice::serve() {
  std::uint8_t buf[256];
  while (!quit_) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 2) > 0) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return;  // the line is gone
      rx_.insert(rx_.end(), buf, buf + n);
      last_rx_ = Clock::now();
    }
    std::lock_guard lock(mu_);
    // frames: scan for the start byte, wait for the whole frame, check the CRC; on a bad
    // length or CRC drop the start byte only and scan on
    for (;;) {
      std::size_t skip = 0;
      while (skip < rx_.size() && rx_[skip] != 0xA5) ++skip;
      rx_.erase(rx_.begin(), rx_.begin() + static_cast<std::ptrdiff_t>(skip));
      if (rx_.size() < 2) break;
      const std::size_t len = rx_[1];
      if (len > 64) {
        rx_.erase(rx_.begin());
        continue;
      }
      if (rx_.size() < len + 7) break;
      const std::uint16_t want = crc(rx_.data() + 1, len + 4);
      if ((rx_[len + 5] | rx_[len + 6] << 8) != want) {
        rx_.erase(rx_.begin());
        continue;
      }
      Frame f;
      f.seq = static_cast<std::uint16_t>(rx_[2] | rx_[3] << 8);
      f.type = rx_[4];
      f.payload.assign(rx_.begin() + 5, rx_.begin() + 5 + static_cast<std::ptrdiff_t>(len));
      rx_.erase(rx_.begin(), rx_.begin() + static_cast<std::ptrdiff_t>(len + 7));
      handle(f);
    }
    // a half-received frame is dropped after 50 ms of silence
    if (!rx_.empty() && Clock::now() - last_rx_ > std::chrono::milliseconds(50)) rx_.clear();
    tick();
  }
}

void MinimalDevice::send(std::uint8_t type, std::uint16_t seq,
                         const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> b{0xA5, static_cast<std::uint8_t>(payload.size()),
                              static_cast<std::uint8_t>(seq & 0xFF),
                              static_cast<std::uint8_t>(seq >> 8), type};
  b.insert(b.end(), payload.begin(), payload.end());
  const std::uint16_t c = crc(b.data() + 1, b.size() - 1);
  b.push_back(static_cast<std::uint8_t>(c & 0xFF));
  b.push_back(static_cast<std::uint8_t>(c >> 8));
  for (std::size_t done = 0; done < b.size();) {
    const ssize_t n = ::write(fd_, b.data() + done, b.size() - done);
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}

void MinimalDevice::finish(std::uint16_t seq, std::uint8_t type, std::vector<std::uint8_t> payload,
                           bool drop) {
  std::vector<std::uint8_t> entry{type};
  entry.insert(entry.end(), payload.begin(), payload.end());
  cache_.emplace_back(seq, entry);
  if (cache_.size() > 64) cache_.pop_front();
  if (!drop) send(type, seq, payload);
}

std::vector<std::uint8_t> MinimalDevice::tip_payload(std::uint8_t code) {
  std::vector<std::uint8_t> b{code};
  put_um(b, tip_);
  return b;
}

void MinimalDevice::handle(const Frame& f) {
  counts_.types.push_back(f.type);
  auto error = [&](std::uint8_t code) { send(0x83, f.seq, tip_payload(code)); };
  if (f.type == 0x01) {
    if (f.payload.size() != 2) return error(2);
    if ((f.payload[0] | f.payload[1] << 8) != 1) return error(4);
    session_ = true;
    cache_.clear();
    const std::string name = "minimal device";
    std::vector<std::uint8_t> ack{1, 0, 0};  // version 1, no joints
    ack.insert(ack.end(), name.begin(), name.end());
    return send(0x81, f.seq, ack);
  }
  if (!session_) return error(3);
  const std::uint8_t flags = static_cast<std::uint8_t>((running_ ? 1 : 0) | (faulted_ ? 2 : 0));
  switch (f.type) {
    case 0x02:
    case 0x03:
    case 0x07:
      return motion(f);
    case 0x04: {
      if (!f.payload.empty()) return error(2);
      std::vector<std::uint8_t> b;
      put_um(b, tip_);
      b.push_back(flags);
      b.push_back(0);
      return send(0x86, f.seq, b);
    }
    case 0x05: {
      if (f.payload.size() != 2) return error(2);
      const auto asked = static_cast<std::uint16_t>(f.payload[0] | f.payload[1] << 8);
      std::vector<std::uint8_t> b{f.payload[0], f.payload[1], 0, flags};
      for (const auto& [s, r] : cache_)
        if (s == asked) {
          b[2] = 2;
          b.insert(b.end(), r.begin(), r.end());
        }
      if (b[2] == 0 && running_ && running_->seq == asked) {
        b[2] = 1;
        ++counts_.in_progress;
      }
      return send(0x87, f.seq, b);
    }
    case 0x06:
      ++counts_.stops;
      if (running_) {
        // cut short where it is: done, commanded = where it stopped, result 1
        finish(running_->seq, 0x82, done(tip_, tip_, 1));
        running_.reset();
      }
      return send(0x82, f.seq, done(tip_, tip_, 0));
    default:
      return error(1);
  }
}

void MinimalDevice::motion(const Frame& f) {
  for (const auto& [s, r] : cache_)
    if (s == f.seq) return send(r[0], f.seq, {r.begin() + 1, r.end()});
  if (running_ && running_->seq == f.seq) {
    ++counts_.copies_busy;
    return send(0x84, f.seq, {});
  }
  if (knobs_.arrives_late_s > 0) {
    late_.emplace_back(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(knobs_.arrives_late_s)),
                       f);
    knobs_.arrives_late_s = 0;
    return;
  }
  const bool home = f.type == 0x07;
  if (home ? !f.payload.empty()
           : f.payload.size() != 13 || f.payload[12] > 1 || (f.type == 0x02 && f.payload[12]))
    return finish(f.seq, 0x83, tip_payload(2));
  if (faulted_) return finish(f.seq, 0x85, tip_payload(1));
  if (running_) return finish(f.seq, 0x83, tip_payload(8));
  Um goal = kHome;
  if (!home)
    for (std::size_t i = 0; i < 3; ++i)
      goal[i] = get_i32(f.payload, 4 * i) + (f.type == 0x02 ? tip_[i] : 0);
  if (f.type == 0x03 && f.payload[12] == 1) {  // a streamed goal: accepted at once, no Busy
    tip_ = goal;
    ++counts_.moves;
    return finish(f.seq, 0x82, done(tip_, goal, 2));
  }
  send(0x84, f.seq, {});
  auto later = [](double s) {
    return Clock::now() +
           std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  };
  running_ = Move{f.seq,
                  goal,
                  later(knobs_.move_time_s),
                  later(knobs_.fault_after_s),
                  knobs_.drop_final,
                  knobs_.wrong_seq_first,
                  knobs_.fault_after_s >= 0};
  knobs_.drop_final = knobs_.wrong_seq_first = false;
  knobs_.fault_after_s = -1;
  tick();
}

void MinimalDevice::tick() {
  while (!late_.empty() && Clock::now() >= late_.front().first) {
    const Frame f = late_.front().second;
    late_.pop_front();
    motion(f);
  }
  if (!running_) return;
  const Move m = *running_;
  if (m.fault && Clock::now() >= m.fault_at) {
    // a drive fault mid-move: the arm stops; the fault is the move's final reply
    faulted_ = true;
    running_.reset();
    auto b = tip_payload(1);
    const std::string text = "motor 2 overcurrent";
    b.insert(b.end(), text.begin(), text.end());
    return finish(m.seq, 0x85, b);
  }
  if (m.fault || Clock::now() < m.done_at) return;
  running_.reset();
  tip_ = m.goal;
  ++counts_.moves;
  if (m.wrong_seq) send(0x82, static_cast<std::uint16_t>(m.seq + 100), done({}, {}, 0));
  finish(m.seq, 0x82, done(tip_, m.goal, 0), m.drop);
}

}  // namespace calfree::test
