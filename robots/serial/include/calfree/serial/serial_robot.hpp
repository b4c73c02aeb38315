// serial: the hardware robot backend. Drives an arm controller over a serial line with the
// calfree serial protocol (docs/serial-protocol.md).
//
// Config keys of `robot: {plugin: serial, ...}`: the members of SerialRobot::Options below, each
// key the member's name (workspace.min_mm is workspace_min_mm), its default the member's
// initializer; their units, ranges and docs are Options::fields() (serial_robot.cpp), from which
// the schema and docs/config.md come.
//
// Faults (no reply within the retry budget, corrupted replies beyond it, garbage, a lost line,
// a fault reply, a move past move_timeout_s): the driver sends a stop where the line still
// works, reports MoveStatus::Fault with the reason, sets state().fault and sends no further
// move. stop() and state() stay safe to call.
#pragma once

#include <calfree/params.hpp>
#include <calfree/robot.hpp>
#include <calfree/serial/protocol.hpp>
#include <calfree/serial/serial_port.hpp>

#include <chrono>
#include <memory>
#include <string>

namespace calfree::serial {

class SerialRobot final : public Robot {
 public:
  // The config keys (the plugin's Parameters), or the options of a driver made in code.
  struct Options {
    std::string port = "/dev/ttyUSB0";      // serial device of the arm controller
    int baud = 115200;                      // Bd, a standard rate (pseudo-terminals ignore it)
    double timeout_s = 0.5;                 // s, wait for a reply to one frame
    double move_timeout_s = 30;             // s, longest a move or home may take
    int retries = 3;                        // lost or corrupted replies tolerated per command
    std::size_t garbage_limit_bytes = 256;  // bytes of noise between frames before faulting
    Vec3 workspace_min_mm{0, -600, 100};    // mm, the tip box; moves are clamped to it
    Vec3 workspace_max_mm{1100, 600, 1200};
    static Fields<Options> fields();
  };
  // What the link went through; for logs, tests and benchmarks.
  struct LinkStats {
    std::uint64_t commands = 0;        // frames sent with a fresh sequence number
    std::uint64_t retransmits = 0;     // frames sent again with the same sequence number
    std::uint64_t status_queries = 0;  // lost motion replies recovered by asking
    std::uint64_t timeouts = 0;        // replies that did not come in timeout_s
    std::uint64_t corrupt_frames = 0;  // CRC errors, oversized and truncated frames
    std::uint64_t garbage_bytes = 0;   // bytes outside frames
    std::uint64_t stale_replies = 0;   // replies to earlier commands, ignored
  };

  using Parameters = Options;
  // The checks across keys (a standard baud rate, the workspace's corners in order,
  // move_timeout_s >= timeout_s); opens nothing.
  static void validate(const Params& p);
  // Opens the port and does the handshake. Throws ConfigError for bad keys, BackendError when
  // the port cannot be opened or the device does not answer the handshake.
  explicit SerialRobot(const Params& p);
  explicit SerialRobot(const Options& o);
  ~SerialRobot() override;

  // Asks the device for its position. On a faulted robot: the last known state, no traffic.
  RobotState do_state() override;
  // Sleeps dt_s while watching the line (fault replies, hang-ups).
  void do_advance(double dt_s) override;
  MoveResult do_home() override;
  void do_stop() override;

  const LinkStats& link_stats() const { return stats_; }
  const std::string& device_name() const { return device_name_; }
  const Options& options() const { return opt_; }

 protected:
  MoveResult do_move_by(const Vec3& delta_mm) override;
  void do_set_goal(const Vec3& tip_mm) override;

 private:
  struct LinkEvent {
    enum class Kind { Frame, Corrupt, Garbage, Timeout, Closed };
    Kind kind = Kind::Timeout;
    Frame frame;
    std::size_t bytes = 0;
  };
  struct Outcome {
    bool ok = false;
    Frame reply;        // ok: the final reply (or a Fault frame of any sequence number)
    std::string error;  // !ok: why the link failed
  };
  using Clock = std::chrono::steady_clock;

  void handshake();
  std::uint16_t next_seq();
  bool send(const Frame& f);
  LinkEvent wait_event(Clock::time_point deadline);
  Outcome transact(MsgType type, std::vector<std::uint8_t> payload, bool motion);
  MoveResult motion(MsgType type, std::vector<std::uint8_t> payload, const Vec3& commanded);
  bool refresh_tip();
  void enter_fault(const std::string& why);
  MoveResult refused() const;
  Vec3 clamp(const Vec3& p) const;

  Options opt_;
  std::unique_ptr<SerialPort> port_;
  FrameParser parser_;
  std::vector<std::uint8_t> rx_;
  std::uint16_t seq_ = 0;
  std::size_t garbage_run_ = 0;
  LinkStats stats_;
  std::string device_name_;
  Clock::time_point start_;

  Vec3 tip_ = Vec3::Zero();
  bool tip_known_ = false;  // false while a streamed goal may be moving the arm
  bool moving_ = false;
  std::vector<double> joints_;
  std::string fault_;
};

}  // namespace calfree::serial
