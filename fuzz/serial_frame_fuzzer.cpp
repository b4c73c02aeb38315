// Fuzz target: the serial protocol's frame parser and payload codecs (robots/serial/protocol.cpp),
// i.e. everything the host does with bytes that arrive on the line.
//
// Input: byte 0 picks how the stream is cut into reads (1..32 bytes each, as a serial port
// delivers them); the rest is the byte stream. Every event of FrameParser is taken out and every
// frame's payload parsed by the codec of its type (a Status reply's cached reply too). Invariants
// checked on the way (a violation aborts, which the fuzzer records as a finding):
//   - no byte is lost or counted twice: frames + garbage + dropped start bytes + the truncated
//     tail add up to the stream, and the parser's stats agree with the events;
//   - a frame re-encodes to the very bytes it came from and decode() accepts them;
//   - a payload that parses re-encodes (where its values fit a frame) to one that parses to the
//     same encoding again.
#include <calfree/serial/protocol.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <span>
#include <stdexcept>
#include <vector>

namespace {

using namespace calfree::serial;
using Bytes = std::vector<std::uint8_t>;

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "serial_frame_fuzzer: invariant broken: %s\n", what);
  std::abort();
}
void require(bool ok, const char* what) {
  if (!ok) finding(what);
}

// parse -> encode -> parse -> encode: the two encodings must agree. A value a frame cannot carry
// (std::invalid_argument from the encoder, e.g. a coordinate beyond kMaxCoordinateMm that an i32
// still holds) ends the check; everything else must round-trip.
template <class P, class Parse>
void round_trip(const std::optional<P>& parsed, Parse parse) {
  if (!parsed) return;
  Bytes once;
  try {
    once = encode_payload(*parsed);
  } catch (const std::invalid_argument&) {
    return;
  }
  const std::optional<P> again = parse(std::span<const std::uint8_t>(once));
  require(again.has_value(), "a re-encoded payload does not parse");
  require(encode_payload(*again) == once, "a payload does not survive parse/encode");
}

void parse_payload(MsgType type, std::span<const std::uint8_t> p, int depth) {
  switch (type) {
    case MsgType::Hello:
      round_trip(parse_hello(p), parse_hello);
      break;
    case MsgType::HelloAck:
      round_trip(parse_hello_ack(p), parse_hello_ack);
      break;
    case MsgType::MoveRel:
    case MsgType::MoveAbs:
      round_trip(parse_move(p), parse_move);
      break;
    case MsgType::Done:
      round_trip(parse_done(p), parse_done);
      break;
    case MsgType::Error:
      round_trip(parse_error(p), parse_error);
      break;
    case MsgType::Fault:
      round_trip(parse_fault(p), parse_fault);
      break;
    case MsgType::Position:
      round_trip(parse_position(p), parse_position);
      break;
    case MsgType::GetStatus:
      round_trip(parse_status_query(p), parse_status_query);
      break;
    case MsgType::Status: {
      const auto s = parse_status(p);
      round_trip(s, parse_status);
      // the driver reads the cached final reply like a fresh one
      if (s && s->reply) {
        require(depth == 0, "a status reply nests another status");
        parse_payload(s->reply->type, s->reply->payload, depth + 1);
      }
      break;
    }
    case MsgType::GetPosition:
    case MsgType::Stop:
    case MsgType::Home:
    case MsgType::Busy:
      break;
  }
  (void)to_string(type);
}

void check_frame(const Frame& f, std::size_t bytes) {
  require(f.payload.size() <= kMaxPayload, "a frame over the payload limit");
  const Bytes wire = encode(f);
  require(wire.size() == bytes, "a frame's event size differs from its encoding");
  Frame back;
  require(decode(wire, &back) == DecodeError::Ok && back == f, "a frame does not decode again");
  (void)to_hex(wire);
  if (is_known(static_cast<std::uint8_t>(f.type))) parse_payload(f.type, f.payload, 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = data[0] % 32 + 1;
  const std::span<const std::uint8_t> stream(data + 1, size - 1);

  // the whole stream as one frame, the way decode() sees it
  Frame single;
  const DecodeError whole = decode(stream, &single);
  (void)to_string(whole);

  FrameParser parser;
  std::size_t consumed = 0;
  std::uint64_t frames = 0, bad_crc = 0, oversized = 0, garbage = 0;
  std::optional<Frame> first;
  auto take = [&](const FrameParser::Event& e) {
    using K = FrameParser::Event::Kind;
    switch (e.kind) {
      case K::Frame:
        check_frame(e.frame, e.bytes);
        if (!first) first = e.frame;
        consumed += e.bytes;
        ++frames;
        break;
      case K::Garbage:
        require(e.bytes > 0, "an empty garbage event");
        consumed += e.bytes;
        garbage += e.bytes;
        break;
      case K::BadCrc:  // only the start byte is dropped: a frame may begin inside
        require(e.bytes >= kHeaderSize + kCrcSize, "a bad-CRC event shorter than a frame");
        consumed += 1;
        ++bad_crc;
        break;
      case K::Oversized:
        consumed += 1;
        ++oversized;
        break;
      case K::Truncated:
        consumed += e.bytes;
        break;
    }
  };
  for (std::size_t at = 0; at < stream.size(); at += chunk) {
    parser.feed(stream.subspan(at, std::min(chunk, stream.size() - at)));
    while (auto e = parser.next()) take(*e);
    require(parser.buffered() < kMaxFrameSize, "the parser holds more than one frame's bytes");
  }
  const std::size_t pending = parser.buffered();
  if (auto e = parser.flush()) {
    require(e->kind == FrameParser::Event::Kind::Truncated && e->bytes == pending,
            "flush() does not return the pending bytes");
    take(*e);
  }
  require(consumed == stream.size(), "bytes lost or counted twice");
  const auto& st = parser.stats();
  require(st.frames == frames && st.crc_errors == bad_crc && st.oversized == oversized &&
              st.garbage_bytes == garbage,
          "the parser's stats disagree with its events");
  if (whole == DecodeError::Ok)
    require(frames == 1 && first && *first == single, "decode() and the parser disagree");
  return 0;
}
