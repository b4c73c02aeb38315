// SerialDevice: the device side of the calfree serial protocol (docs/serial-protocol.md),
// serving any calfree::Robot on a file descriptor (the master side of a pseudo-terminal, or a
// real serial port). `calfree twin` puts the simulated robot of a config behind it, so the
// `serial` robot plugin drives the simulation exactly as it would drive the arm.
//
// Exactly once: the final reply of every motion command (relative move, absolute move, home)
// is cached by sequence number (the last 64 commands); a motion command whose sequence number
// is cached is not executed again, its cached reply is sent instead. A status query returns
// the cached reply of the command asked about, "in progress" while it runs, or "unknown" if it
// never arrived.
//
// A waited move runs while the serving loop keeps answering: the robot executes it at once
// (under robot_mutex()), but its final reply is held until after_motion has returned (on a
// thread of its own) and, with move_speed_mm_s, until the tip could have travelled it. In the
// meantime status says "in progress", position says "moving", a copy of the move gets Busy
// again, another motion command gets Error busy, and stop ends the move (docs/serial-protocol.md,
// "Device behaviour in detail").
//
// Fault injection (DeviceFaults) makes the device misbehave on purpose for tests. "Final
// replies" are every reply except the handshake ack and the Busy acks of motion commands;
// "motion commands" count fresh ones only (not retransmissions), after the handshake.
#pragma once

#include <calfree/robot.hpp>
#include <calfree/serial/protocol.hpp>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>

namespace calfree::twin {

struct DeviceFaults {
  int drop_every = 0;        // drop every Nth final reply (0: never)
  int corrupt_every = 0;     // flip one bit (never in the length byte) of every Nth final reply
  int garbage_every = 0;     // send 16 noise bytes before every Nth final reply
  double delay_s = 0;        // hold every reply this long before sending it
  int stall_after = 0;       // serve N motion commands, then ignore everything (0: never)
  int disconnect_after = 0;  // serve N motion commands; on the next, ack it and hang up
  int fault_after = 0;       // serve N motion commands; from the next on, latch a drive fault
  bool any() const {
    return drop_every || corrupt_every || garbage_every || delay_s > 0 || stall_after ||
           disconnect_after || fault_after;
  }
};

struct DeviceOptions {
  std::string name = "calfree twin";  // sent in the handshake ack (up to 32 bytes)
  DeviceFaults faults;
  bool realtime = true;      // let robot time pass with the wall clock (advance()) between commands
  double max_step_s = 0.05;  // longest advance() per tick of the serving loop
  bool ack_motion = true;    // send Busy when a motion command is accepted
  // Hardware timing (not faults): makes the twin as slow as a real arm on a real line.
  int baud = 0;                // write no faster than baud / 10 bytes per second (0: at once)
  double latency_s = 0;        // send each reply this long after it is ready
  double move_speed_mm_s = 0;  // > 0: hold a waited move's final reply (in progress meanwhile)
                               // until the tip could have travelled the move at this speed
  std::uint64_t seed = 1;      // of the noise bytes
  // Called after every home command the robot executed (not for retransmissions), with the
  // robot's result and robot_mutex() held, before the reply is sent: what the world does when
  // the arm is home (the twin's --target-on-home puts the target ball somewhere new).
  std::function<void(const MoveResult&)> after_home;
  // Called after every waited motion (relative, absolute, home; not streamed goals) the robot
  // executed, on a thread of its own without robot_mutex(); the move's final reply waits for it
  // while the device keeps serving: HardwareTwin waits here until its cameras have published a
  // frame of the arm after the move.
  std::function<void()> after_motion;
};

class SerialDevice {
 public:
  struct Counters {
    std::uint64_t frames = 0;              // valid frames received
    std::uint64_t bad_frames = 0;          // corrupted or oversized frames received (ignored)
    std::uint64_t motion_commands = 0;     // fresh motion commands received
    std::uint64_t executed_moves = 0;      // motion commands that reached the robot
    std::uint64_t retransmits_served = 0;  // motion commands answered from the cache
    std::uint64_t final_replies = 0;
    // the faults injected (DeviceFaults): final replies dropped, corrupted, preceded by noise,
    // held back by the delay
    std::uint64_t dropped = 0, corrupted = 0, noisy = 0, delayed = 0;
  };

  // Serves `robot` on `fd`, which it takes over (closes it when done or on a hang-up). The
  // robot must outlive the device; lock robot_mutex() to touch it while the device runs.
  SerialDevice(Robot& robot, int fd, DeviceOptions options = {});
  ~SerialDevice();
  SerialDevice(const SerialDevice&) = delete;
  SerialDevice& operator=(const SerialDevice&) = delete;

  // Serves in a background thread until stop(), the destructor, or a hang-up.
  void start();
  void stop();
  // Serves in the calling thread for `timeout_s`; false once the line is gone.
  bool serve_for(double timeout_s);

  std::mutex& robot_mutex() { return robot_mu_; }
  bool connected() const { return fd_.load() >= 0; }
  bool faulted() const { return fault_latched_; }
  Counters counters() const;

 private:
  void handle(const serial::Frame& f);
  void handle_motion(const serial::Frame& f);
  // The final reply of a motion command refused or answered at once, or nullopt when it runs
  // (running_) or the line was hung up.
  std::optional<serial::Frame> start_motion(const serial::Frame& f, std::uint64_t n);
  void finish_motion(std::uint16_t seq, const serial::Frame& reply);
  void finish_running();
  void tick_running();
  Vec3 tip_now();  // takes robot_mutex()
  serial::Frame error_reply(std::uint16_t seq, serial::ErrorCode code, const std::string& text);
  void send_raw(const serial::Frame& f);
  void send_final(const serial::Frame& f);
  void queue_bytes(std::vector<std::uint8_t> b);
  void flush_out(bool all);
  void write_bytes(std::span<const std::uint8_t> b);
  void write_all(std::span<const std::uint8_t> b);
  const serial::Frame* cached(std::uint16_t seq) const;
  serial::Frame fault_reply(std::uint16_t seq, serial::FaultCode code, const std::string& text);
  void hang_up();
  void tick_time();

  Robot& robot_;
  std::atomic<int> fd_;
  DeviceOptions opt_;
  std::mutex robot_mu_;
  mutable std::mutex counters_mu_;
  Counters counters_;
  serial::FrameParser parser_;
  std::chrono::steady_clock::time_point last_rx_;
  std::deque<std::pair<std::uint16_t, serial::Frame>> cache_;
  struct Running {
    std::uint16_t seq = 0;
    serial::Frame reply;  // sent once `until` has passed and `settled` is ready
    std::chrono::steady_clock::time_point until;
    std::future<void> settled;  // after_motion, on a thread of its own
  };
  std::optional<Running> running_;
  struct Outgoing {
    std::chrono::steady_clock::time_point due;
    std::vector<std::uint8_t> bytes;
  };
  std::deque<Outgoing> outbox_;
  bool session_ = false;
  bool stalled_ = false;
  std::atomic<bool> fault_latched_{false};
  serial::FaultCode fault_code_ = serial::FaultCode::Drive;
  std::string fault_text_;
  std::mt19937_64 rng_;
  std::chrono::steady_clock::time_point last_tick_;
  std::jthread thread_;
};

}  // namespace calfree::twin
