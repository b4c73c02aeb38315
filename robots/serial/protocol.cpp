#include <calfree/serial/protocol.hpp>

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace calfree::serial {

const char* to_string(MsgType type) {
  switch (type) {
    case MsgType::Hello:
      return "hello";
    case MsgType::MoveRel:
      return "move_rel";
    case MsgType::MoveAbs:
      return "move_abs";
    case MsgType::GetPosition:
      return "get_position";
    case MsgType::GetStatus:
      return "get_status";
    case MsgType::Stop:
      return "stop";
    case MsgType::Home:
      return "home";
    case MsgType::HelloAck:
      return "hello_ack";
    case MsgType::Done:
      return "done";
    case MsgType::Error:
      return "error";
    case MsgType::Busy:
      return "busy";
    case MsgType::Fault:
      return "fault";
    case MsgType::Position:
      return "position";
    case MsgType::Status:
      return "status";
  }
  return "unknown";
}

bool is_known(std::uint8_t t) { return (t >= 0x01 && t <= 0x07) || (t >= 0x81 && t <= 0x87); }

bool is_motion(MsgType t) {
  return t == MsgType::MoveRel || t == MsgType::MoveAbs || t == MsgType::Home;
}

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::None:
      return "none";
    case ErrorCode::UnknownType:
      return "unknown message type";
    case ErrorCode::BadPayload:
      return "bad payload";
    case ErrorCode::NoSession:
      return "no session (handshake first)";
    case ErrorCode::VersionMismatch:
      return "protocol version mismatch";
    case ErrorCode::Unreachable:
      return "unreachable";
    case ErrorCode::Collision:
      return "collision";
    case ErrorCode::MoveTimeout:
      return "move timeout";
    case ErrorCode::Busy:
      return "busy";
  }
  return "unknown error";
}

const char* to_string(FaultCode code) {
  switch (code) {
    case FaultCode::Drive:
      return "drive fault";
    case FaultCode::Robot:
      return "robot fault";
    case FaultCode::Emergency:
      return "emergency stop";
  }
  return "unknown fault";
}

const char* to_string(DecodeError e) {
  switch (e) {
    case DecodeError::Ok:
      return "ok";
    case DecodeError::Truncated:
      return "truncated frame";
    case DecodeError::BadStart:
      return "no start byte";
    case DecodeError::Oversized:
      return "payload length over the limit";
    case DecodeError::BadCrc:
      return "CRC mismatch";
    case DecodeError::TrailingBytes:
      return "bytes after the frame";
  }
  return "?";
}

std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (std::uint8_t b : bytes) {
    crc ^= static_cast<std::uint16_t>(b) << 8;
    for (int i = 0; i < 8; ++i)
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

std::vector<std::uint8_t> encode(const Frame& f) {
  if (f.payload.size() > kMaxPayload)
    throw std::invalid_argument("serial frame: payload of " + std::to_string(f.payload.size()) +
                                " bytes exceeds " + std::to_string(kMaxPayload));
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderSize + f.payload.size() + kCrcSize);
  out.push_back(kStartByte);
  out.push_back(static_cast<std::uint8_t>(f.payload.size()));
  out.push_back(static_cast<std::uint8_t>(f.seq & 0xFF));
  out.push_back(static_cast<std::uint8_t>(f.seq >> 8));
  out.push_back(static_cast<std::uint8_t>(f.type));
  out.insert(out.end(), f.payload.begin(), f.payload.end());
  const std::uint16_t crc = crc16(std::span(out).subspan(1));
  out.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  out.push_back(static_cast<std::uint8_t>(crc >> 8));
  return out;
}

namespace {

// Checks the frame at the start of `b` (which begins with the start byte and holds at least
// the whole frame). Returns Ok and fills `out`, or BadCrc / Oversized.
DecodeError check_frame(std::span<const std::uint8_t> b, Frame* out) {
  const std::size_t len = b[1];
  const std::size_t total = kHeaderSize + len + kCrcSize;
  const std::uint16_t want = crc16(b.subspan(1, kHeaderSize - 1 + len));
  const std::uint16_t got =
      static_cast<std::uint16_t>(b[total - 2] | (static_cast<std::uint16_t>(b[total - 1]) << 8));
  if (want != got) return DecodeError::BadCrc;
  if (out) {
    out->seq = static_cast<std::uint16_t>(b[2] | (static_cast<std::uint16_t>(b[3]) << 8));
    out->type = static_cast<MsgType>(b[4]);
    out->payload.assign(b.begin() + kHeaderSize, b.begin() + kHeaderSize + len);
  }
  return DecodeError::Ok;
}

}  // namespace

DecodeError decode(std::span<const std::uint8_t> b, Frame* out) {
  if (b.empty()) return DecodeError::Truncated;
  if (b[0] != kStartByte) return DecodeError::BadStart;
  if (b.size() < 2) return DecodeError::Truncated;
  if (b[1] > kMaxPayload) return DecodeError::Oversized;
  const std::size_t total = kHeaderSize + b[1] + kCrcSize;
  if (b.size() < total) return DecodeError::Truncated;
  const DecodeError e = check_frame(b.first(total), out);
  if (e != DecodeError::Ok) return e;
  return b.size() > total ? DecodeError::TrailingBytes : DecodeError::Ok;
}

// ---- FrameParser ----

void FrameParser::feed(std::span<const std::uint8_t> bytes) {
  // compact now and then so the buffer does not grow with the stream
  if (pos_ > 0 && pos_ >= buf_.size() / 2) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos_));
    pos_ = 0;
  }
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
}

std::optional<FrameParser::Event> FrameParser::next() {
  // skip to the next start byte; the skipped bytes are one Garbage event
  std::size_t skipped = 0;
  while (pos_ < buf_.size() && buf_[pos_] != kStartByte) {
    ++pos_;
    ++skipped;
  }
  if (skipped > 0) {
    stats_.garbage_bytes += skipped;
    Event e;
    e.kind = Event::Kind::Garbage;
    e.bytes = skipped;
    return e;
  }
  const std::span<const std::uint8_t> b = std::span(buf_).subspan(pos_);
  if (b.size() < 2) return std::nullopt;
  if (b[1] > kMaxPayload) {
    ++pos_;  // drop the start byte only: a real frame may begin inside
    ++stats_.oversized;
    Event e;
    e.kind = Event::Kind::Oversized;
    e.bytes = 1;
    return e;
  }
  const std::size_t total = kHeaderSize + b[1] + kCrcSize;
  if (b.size() < total) return std::nullopt;
  Event e;
  if (check_frame(b.first(total), &e.frame) != DecodeError::Ok) {
    ++pos_;
    ++stats_.crc_errors;
    e.kind = Event::Kind::BadCrc;
    e.bytes = total;
    return e;
  }
  pos_ += total;
  ++stats_.frames;
  e.kind = Event::Kind::Frame;
  e.bytes = total;
  return e;
}

std::optional<FrameParser::Event> FrameParser::flush() {
  const std::size_t n = buffered();
  buf_.clear();
  pos_ = 0;
  if (n == 0) return std::nullopt;
  ++stats_.truncated;
  Event e;
  e.kind = Event::Kind::Truncated;
  e.bytes = n;
  return e;
}

void FrameParser::reset() {
  buf_.clear();
  pos_ = 0;
  stats_ = {};
}

// ---- payloads ----

namespace {

class Writer {
 public:
  void u8(std::uint8_t v) { b_.push_back(v); }
  void u16(std::uint16_t v) {
    u8(static_cast<std::uint8_t>(v & 0xFF));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void i32(std::int32_t v) {
    const auto u = static_cast<std::uint32_t>(v);
    for (int i = 0; i < 4; ++i) u8(static_cast<std::uint8_t>((u >> (8 * i)) & 0xFF));
  }
  // mm -> micrometres, rad -> microradians
  void micro(double v, const char* what) {
    if (!std::isfinite(v) || std::abs(v) > kMaxCoordinateMm)
      throw std::invalid_argument(std::string("serial payload: ") + what + " " + std::to_string(v) +
                                  " cannot be sent");
    i32(static_cast<std::int32_t>(std::llround(v * 1000.0)));
  }
  void vec(const Vec3& v) {
    for (int i = 0; i < 3; ++i) micro(v[i], "coordinate");
  }
  void text(const std::string& s) {
    if (s.size() > kMaxText)
      throw std::invalid_argument("serial payload: text over " + std::to_string(kMaxText) +
                                  " bytes");
    b_.insert(b_.end(), s.begin(), s.end());
  }
  void bytes(std::span<const std::uint8_t> s) { b_.insert(b_.end(), s.begin(), s.end()); }
  std::vector<std::uint8_t> take() { return std::move(b_); }

 private:
  std::vector<std::uint8_t> b_;
};

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> b) : b_(b) {}
  bool ok() const { return ok_; }
  std::size_t left() const { return b_.size() - pos_; }
  std::uint8_t u8() {
    if (left() < 1) return fail();
    return b_[pos_++];
  }
  std::uint16_t u16() {
    const std::uint16_t lo = u8();
    const std::uint16_t hi = u8();
    return static_cast<std::uint16_t>(lo | (hi << 8));
  }
  std::int32_t i32() {
    std::uint32_t u = 0;
    for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(u8()) << (8 * i);
    return static_cast<std::int32_t>(u);
  }
  double micro() { return i32() / 1000.0; }
  Vec3 vec() {
    Vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = micro();
    return v;
  }
  std::string rest_text() {
    if (left() > kMaxText) fail();
    std::string s(b_.begin() + static_cast<std::ptrdiff_t>(pos_), b_.end());
    pos_ = b_.size();
    return s;
  }
  std::span<const std::uint8_t> rest() {
    auto s = b_.subspan(pos_);
    pos_ = b_.size();
    return s;
  }
  // true when everything was read and nothing is left
  bool done() const { return ok_ && pos_ == b_.size(); }

 private:
  std::uint8_t fail() {
    ok_ = false;
    return 0;
  }
  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

template <class T>
std::optional<T> finish(const Reader& r, T value) {
  if (!r.done()) return std::nullopt;
  return value;
}

}  // namespace

std::vector<std::uint8_t> encode_payload(const HelloPayload& p) {
  Writer w;
  w.u16(p.version);
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const HelloAckPayload& p) {
  Writer w;
  w.u16(p.version);
  w.u8(p.joints);
  w.text(p.name);
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const MovePayload& p) {
  Writer w;
  w.vec(p.mm);
  w.u8(static_cast<std::uint8_t>(p.mode));
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const DonePayload& p) {
  Writer w;
  w.vec(p.tip_mm);
  w.vec(p.commanded_mm);
  w.u8(static_cast<std::uint8_t>(p.result));
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const ErrorPayload& p) {
  Writer w;
  w.u8(static_cast<std::uint8_t>(p.code));
  w.vec(p.tip_mm);
  w.text(p.text);
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const FaultPayload& p) {
  Writer w;
  w.u8(static_cast<std::uint8_t>(p.code));
  w.vec(p.tip_mm);
  w.text(p.text);
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const PositionPayload& p) {
  if (p.joints.size() > kMaxJoints)
    throw std::invalid_argument("serial payload: more than " + std::to_string(kMaxJoints) +
                                " joints");
  Writer w;
  w.vec(p.tip_mm);
  w.u8(static_cast<std::uint8_t>((p.moving ? 1 : 0) | (p.faulted ? 2 : 0)));
  w.u8(static_cast<std::uint8_t>(p.joints.size()));
  for (double q : p.joints) w.micro(q, "joint");
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const StatusQuery& p) {
  Writer w;
  w.u16(p.seq);
  return w.take();
}
std::vector<std::uint8_t> encode_payload(const StatusPayload& p) {
  Writer w;
  w.u16(p.seq);
  w.u8(static_cast<std::uint8_t>(p.state));
  w.u8(static_cast<std::uint8_t>((p.moving ? 1 : 0) | (p.faulted ? 2 : 0)));
  if (p.state == CommandState::Finished) {
    if (!p.reply) throw std::invalid_argument("serial payload: finished status without reply");
    w.u8(static_cast<std::uint8_t>(p.reply->type));
    w.bytes(p.reply->payload);
  }
  auto out = w.take();
  if (out.size() > kMaxPayload) throw std::invalid_argument("serial payload: status too long");
  return out;
}

std::optional<HelloPayload> parse_hello(std::span<const std::uint8_t> b) {
  Reader r(b);
  HelloPayload p;
  p.version = r.u16();
  return finish(r, p);
}
std::optional<HelloAckPayload> parse_hello_ack(std::span<const std::uint8_t> b) {
  Reader r(b);
  HelloAckPayload p;
  p.version = r.u16();
  p.joints = r.u8();
  p.name = r.rest_text();
  if (p.joints > kMaxJoints) return std::nullopt;
  return finish(r, p);
}
std::optional<MovePayload> parse_move(std::span<const std::uint8_t> b) {
  Reader r(b);
  MovePayload p;
  p.mm = r.vec();
  const std::uint8_t mode = r.u8();
  if (mode > 1) return std::nullopt;
  p.mode = static_cast<MoveMode>(mode);
  return finish(r, p);
}
std::optional<DonePayload> parse_done(std::span<const std::uint8_t> b) {
  Reader r(b);
  DonePayload p;
  p.tip_mm = r.vec();
  p.commanded_mm = r.vec();
  const std::uint8_t res = r.u8();
  if (res > 2) return std::nullopt;
  p.result = static_cast<DoneResult>(res);
  return finish(r, p);
}
std::optional<ErrorPayload> parse_error(std::span<const std::uint8_t> b) {
  Reader r(b);
  ErrorPayload p;
  p.code = static_cast<ErrorCode>(r.u8());
  p.tip_mm = r.vec();
  p.text = r.rest_text();
  return finish(r, p);
}
std::optional<FaultPayload> parse_fault(std::span<const std::uint8_t> b) {
  Reader r(b);
  FaultPayload p;
  p.code = static_cast<FaultCode>(r.u8());
  p.tip_mm = r.vec();
  p.text = r.rest_text();
  return finish(r, p);
}
std::optional<PositionPayload> parse_position(std::span<const std::uint8_t> b) {
  Reader r(b);
  PositionPayload p;
  p.tip_mm = r.vec();
  const std::uint8_t flags = r.u8();
  p.moving = flags & 1;
  p.faulted = flags & 2;
  const std::uint8_t n = r.u8();
  if (!r.ok() || n > kMaxJoints) return std::nullopt;
  for (int i = 0; i < n; ++i) p.joints.push_back(r.micro());
  return finish(r, p);
}
std::optional<StatusQuery> parse_status_query(std::span<const std::uint8_t> b) {
  Reader r(b);
  StatusQuery p;
  p.seq = r.u16();
  return finish(r, p);
}
std::optional<StatusPayload> parse_status(std::span<const std::uint8_t> b) {
  Reader r(b);
  StatusPayload p;
  p.seq = r.u16();
  const std::uint8_t state = r.u8();
  const std::uint8_t flags = r.u8();
  if (!r.ok() || state > 2) return std::nullopt;
  p.state = static_cast<CommandState>(state);
  p.moving = flags & 1;
  p.faulted = flags & 2;
  if (p.state == CommandState::Finished) {
    const std::uint8_t type = r.u8();
    if (!r.ok() || !is_known(type) || type < 0x80) return std::nullopt;
    const auto rest = r.rest();
    p.reply = Frame{static_cast<MsgType>(type), p.seq, {rest.begin(), rest.end()}};
  }
  return finish(r, p);
}

std::string to_hex(std::span<const std::uint8_t> bytes) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::snprintf(buf, sizeof buf, i ? " %02x" : "%02x", bytes[i]);
    s += buf;
  }
  return s;
}

}  // namespace calfree::serial
