// The calfree serial protocol: framing, CRC, message payloads and an incremental frame parser.
// docs/serial-protocol.md is the full specification; this header is its code.
//
// Frame (all multi-byte fields little-endian):
//   [0]      start byte 0xA5
//   [1]      payload length L, 0..64
//   [2..3]   sequence number (u16)
//   [4]      message type
//   [5..]    payload, L bytes
//   [5+L..]  CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over bytes [1, 5+L), u16
//
// Lengths are in micrometres (i32) and angles in microradians (i32) on the wire; the structs
// below use mm and rad like the rest of calfree.
#pragma once

#include <calfree/types.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace calfree::serial {

inline constexpr std::uint8_t kStartByte = 0xA5;
inline constexpr std::uint16_t kProtocolVersion = 1;
inline constexpr std::size_t kMaxPayload = 64;
inline constexpr std::size_t kHeaderSize = 5;  // start, length, seq (2), type
inline constexpr std::size_t kCrcSize = 2;
inline constexpr std::size_t kMaxFrameSize = kHeaderSize + kMaxPayload + kCrcSize;
inline constexpr std::size_t kMaxText = 32;    // longest text in an error or fault reply
inline constexpr std::size_t kMaxJoints = 12;  // most joints a position reply carries
// Largest |coordinate| a frame can carry: i32 micrometres.
inline constexpr double kMaxCoordinateMm = 2147483.0;

enum class MsgType : std::uint8_t {
  // host -> device
  Hello = 0x01,        // start a session; payload HelloPayload
  MoveRel = 0x02,      // relative tip move; payload MovePayload
  MoveAbs = 0x03,      // absolute tip move; payload MovePayload (mode: wait or stream)
  GetPosition = 0x04,  // no payload; reply Position
  GetStatus = 0x05,    // payload StatusQuery; reply Status
  Stop = 0x06,         // no payload; reply Done
  Home = 0x07,         // no payload; reply Done when home is reached
  // device -> host; the sequence number is the one of the command answered
  HelloAck = 0x81,  // HelloAckPayload
  Done = 0x82,      // DonePayload
  Error = 0x83,     // ErrorPayload: the command was refused or the move failed; not a fault
  Busy = 0x84,      // no payload: a motion command was accepted and is running
  Fault = 0x85,     // FaultPayload: the device is faulted and stopped (latched)
  Position = 0x86,  // PositionPayload
  Status = 0x87,    // StatusPayload
};
const char* to_string(MsgType type);
bool is_known(std::uint8_t type);
// Relative move, absolute move and home: the commands that move the arm. Only these are cached
// by sequence number and never executed twice.
bool is_motion(MsgType type);

enum class ErrorCode : std::uint8_t {
  None = 0,
  UnknownType = 1,      // message type unknown, or a reply type sent to the device
  BadPayload = 2,       // payload length or content wrong for the type
  NoSession = 3,        // a command before the handshake
  VersionMismatch = 4,  // the handshake asked for a protocol version the device does not speak
  Unreachable = 5,      // no joint solution for the goal; the arm did not move
  Collision = 6,        // the arm touched itself or the world; stopped where it was
  MoveTimeout = 7,      // the arm did not settle in the device's own move time limit
  Busy = 8,             // another motion is still running
};
const char* to_string(ErrorCode code);

enum class FaultCode : std::uint8_t {
  Drive = 1,      // the drive or controller reported a fault
  Robot = 2,      // the robot backend behind the device reported a fault
  Emergency = 3,  // emergency stop
};
const char* to_string(FaultCode code);

struct Frame {
  MsgType type = MsgType::Hello;
  std::uint16_t seq = 0;
  std::vector<std::uint8_t> payload;
  friend bool operator==(const Frame&, const Frame&) = default;
};

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.
// Check value: crc16("123456789") == 0x29B1.
std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF);

// Encodes one frame. Throws std::invalid_argument for a payload over kMaxPayload.
std::vector<std::uint8_t> encode(const Frame& frame);

enum class DecodeError { Ok, Truncated, BadStart, Oversized, BadCrc, TrailingBytes };
const char* to_string(DecodeError error);
// Decodes exactly one frame that fills `bytes` completely.
DecodeError decode(std::span<const std::uint8_t> bytes, Frame* out);

// Incremental parser for a byte stream: feed bytes as they come, take events out with next().
// It resynchronises after anything that is not a frame by dropping the start byte of the bad
// frame and scanning on for the next start byte, so a good frame right after a bad one is found.
class FrameParser {
 public:
  struct Event {
    enum class Kind { Frame, BadCrc, Oversized, Garbage, Truncated };
    Kind kind = Kind::Frame;
    Frame frame;            // Kind::Frame
    std::size_t bytes = 0;  // bytes skipped (Garbage, Truncated) or in the bad frame
  };
  struct Stats {
    std::uint64_t frames = 0, crc_errors = 0, oversized = 0, garbage_bytes = 0, truncated = 0;
  };

  void feed(std::span<const std::uint8_t> bytes);
  // The next event, or nullopt when more bytes are needed.
  std::optional<Event> next();
  // Drops a partial frame left in the buffer (the line went quiet in the middle of one) and
  // returns it as a Truncated event; nullopt if nothing was pending.
  std::optional<Event> flush();
  std::size_t buffered() const { return buf_.size() - pos_; }
  const Stats& stats() const { return stats_; }
  void reset();

 private:
  std::vector<std::uint8_t> buf_;
  std::size_t pos_ = 0;
  Stats stats_;
};

// ---- payloads ----

struct HelloPayload {
  std::uint16_t version = kProtocolVersion;
};
struct HelloAckPayload {
  std::uint16_t version = kProtocolVersion;
  std::uint8_t joints = 0;  // number of joints the device reports in Position
  std::string name;         // device name, up to kMaxText bytes
};
enum class MoveMode : std::uint8_t {
  Wait = 0,    // reply Done when the arm has settled
  Stream = 1,  // MoveAbs only: replace the streamed goal, reply Done at once (result Accepted)
};
struct MovePayload {
  Vec3 mm = Vec3::Zero();  // delta (MoveRel) or tip goal (MoveAbs), base frame
  MoveMode mode = MoveMode::Wait;
};
enum class DoneResult : std::uint8_t { Reached = 0, Clamped = 1, Accepted = 2 };
struct DonePayload {
  Vec3 tip_mm = Vec3::Zero();        // tip position reached
  Vec3 commanded_mm = Vec3::Zero();  // goal after the device's own clamping
  DoneResult result = DoneResult::Reached;
};
struct ErrorPayload {
  ErrorCode code = ErrorCode::None;
  Vec3 tip_mm = Vec3::Zero();
  std::string text;  // up to kMaxText bytes
};
struct FaultPayload {
  FaultCode code = FaultCode::Drive;
  Vec3 tip_mm = Vec3::Zero();
  std::string text;  // up to kMaxText bytes
};
struct PositionPayload {
  Vec3 tip_mm = Vec3::Zero();
  bool moving = false;
  bool faulted = false;
  std::vector<double> joints;  // rad, up to kMaxJoints
};
struct StatusQuery {
  std::uint16_t seq = 0;  // the command asked about
};
enum class CommandState : std::uint8_t {
  Unknown = 0,     // never received (or forgotten): safe to send again with the same seq
  InProgress = 1,  // running; its final reply will follow
  Finished = 2,    // finished; `reply` is the final reply, as sent the first time
};
struct StatusPayload {
  std::uint16_t seq = 0;  // the command asked about
  CommandState state = CommandState::Unknown;
  bool moving = false;
  bool faulted = false;
  std::optional<Frame> reply;  // Finished: the cached final reply (type and payload)
};

// Payload codecs. The parse functions return nullopt for a payload of the wrong size or with
// values out of range; the encode functions throw std::invalid_argument for values a frame
// cannot carry (non-finite or beyond kMaxCoordinateMm, text or joint lists too long).
std::vector<std::uint8_t> encode_payload(const HelloPayload& p);
std::vector<std::uint8_t> encode_payload(const HelloAckPayload& p);
std::vector<std::uint8_t> encode_payload(const MovePayload& p);
std::vector<std::uint8_t> encode_payload(const DonePayload& p);
std::vector<std::uint8_t> encode_payload(const ErrorPayload& p);
std::vector<std::uint8_t> encode_payload(const FaultPayload& p);
std::vector<std::uint8_t> encode_payload(const PositionPayload& p);
std::vector<std::uint8_t> encode_payload(const StatusQuery& p);
std::vector<std::uint8_t> encode_payload(const StatusPayload& p);

std::optional<HelloPayload> parse_hello(std::span<const std::uint8_t> b);
std::optional<HelloAckPayload> parse_hello_ack(std::span<const std::uint8_t> b);
std::optional<MovePayload> parse_move(std::span<const std::uint8_t> b);
std::optional<DonePayload> parse_done(std::span<const std::uint8_t> b);
std::optional<ErrorPayload> parse_error(std::span<const std::uint8_t> b);
std::optional<FaultPayload> parse_fault(std::span<const std::uint8_t> b);
std::optional<PositionPayload> parse_position(std::span<const std::uint8_t> b);
std::optional<StatusQuery> parse_status_query(std::span<const std::uint8_t> b);
std::optional<StatusPayload> parse_status(std::span<const std::uint8_t> b);

// Frame with an encoded payload, for brevity at call sites.
template <class P>
Frame make_frame(MsgType type, std::uint16_t seq, const P& payload) {
  return Frame{type, seq, encode_payload(payload)};
}
inline Frame make_frame(MsgType type, std::uint16_t seq) { return Frame{type, seq, {}}; }

// "a5 19 07 00 02 ..." for logs and docs.
std::string to_hex(std::span<const std::uint8_t> bytes);

}  // namespace calfree::serial
