// A second device of the calfree serial protocol, written from docs/serial-protocol.md alone
// (its own CRC, frames and parser; nothing of robots/serial), so the conformance test shows
// that the document is enough to build a device the real driver works with. It serves a point
// robot: the tip jumps to a move's goal when the move ends, `move_time_s` after its Busy.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace calfree::test {

class MinimalDevice {
 public:
  using Um = std::array<std::int32_t, 3>;  // a tip position in micrometres
  static constexpr Um kHome{450000, 0, 600000};

  // Knobs for the next motion command (set before the driver sends it).
  struct Knobs {
    double move_time_s = 0;        // every waited move: in progress this long
    bool drop_final = false;       // the next move's final reply is lost on the line
    bool wrong_seq_first = false;  // the next move's final reply comes after a stray one
    double fault_after_s = -1;     // the next move faults this long after its Busy
    double arrives_late_s = 0;     // the next move's first copy is read this much later
  };
  struct Counts {
    int moves = 0;        // moves executed (the tip moved)
    int copies_busy = 0;  // copies of a running move answered with Busy
    int in_progress = 0;  // status replies "in progress"
    int stops = 0;
    std::vector<std::uint8_t> types;  // every command received, in order
  };

  explicit MinimalDevice(int fd);  // serves fd (a pty master) until destroyed; closes it
  ~MinimalDevice();

  void set(const Knobs& k);
  Um tip();
  Counts counts();
  // The cached final reply (type, payload) of motion command `seq`.
  std::optional<std::vector<std::uint8_t>> cached(std::uint16_t seq);

 private:
  struct Frame {
    std::uint16_t seq = 0;
    std::uint8_t type = 0;
    std::vector<std::uint8_t> payload;
  };
  using Clock = std::chrono::steady_clock;
  struct Move {
    std::uint16_t seq = 0;
    Um goal{};
    Clock::time_point done_at, fault_at;
    bool drop = false, wrong_seq = false, fault = false;
  };

  void serve();
  void handle(const Frame& f);
  void motion(const Frame& f);
  void tick();
  void send(std::uint8_t type, std::uint16_t seq, const std::vector<std::uint8_t>& payload);
  void finish(std::uint16_t seq, std::uint8_t type, std::vector<std::uint8_t> payload,
              bool drop = false);
  std::vector<std::uint8_t> tip_payload(std::uint8_t code);

  int fd_;
  std::mutex mu_;
  Knobs knobs_;
  Counts counts_;
  Um tip_ = kHome;
  bool session_ = false, faulted_ = false;
  std::optional<Move> running_;
  std::deque<std::pair<std::uint16_t, std::vector<std::uint8_t>>> cache_;  // type + payload
  std::deque<std::pair<Clock::time_point, Frame>> late_;
  std::vector<std::uint8_t> rx_;
  Clock::time_point last_rx_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace calfree::test
