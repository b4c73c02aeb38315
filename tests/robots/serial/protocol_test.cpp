#include <calfree/serial/protocol.hpp>

#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <random>
#include <sstream>
#include <string_view>

namespace calfree::serial {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Kind = FrameParser::Event::Kind;

Frame move_frame(std::uint16_t seq = 7) {
  return make_frame(MsgType::MoveRel, seq, MovePayload{Vec3(10, -5, 2.5), MoveMode::Wait});
}

// All events the parser gives for `bytes`.
std::vector<FrameParser::Event> parse_all(FrameParser& p, const Bytes& bytes) {
  p.feed(bytes);
  std::vector<FrameParser::Event> out;
  while (auto e = p.next()) out.push_back(*e);
  return out;
}

std::vector<Frame> frames_of(const std::vector<FrameParser::Event>& events) {
  std::vector<Frame> out;
  for (const auto& e : events)
    if (e.kind == Kind::Frame) out.push_back(e.frame);
  return out;
}

TEST(SerialCrc, CheckValueOfCcittFalse) {
  constexpr std::string_view s = "123456789";
  const Bytes b(s.begin(), s.end());
  EXPECT_EQ(crc16(b), 0x29B1);
  EXPECT_EQ(crc16({}), 0xFFFF);
}

TEST(SerialFrame, WorkedExampleOfTheDocs) {
  // docs/serial-protocol.md: move_rel #7 by (10, -5, 2.5) mm, its busy ack and its done reply
  EXPECT_EQ(to_hex(encode(move_frame())),
            "a5 0d 07 00 02 10 27 00 00 78 ec ff ff c4 09 00 00 00 39 a6");
  EXPECT_EQ(to_hex(encode(make_frame(MsgType::Busy, 7))), "a5 00 07 00 84 5c d0");
  const Vec3 tip(460, -5, 602.5);
  EXPECT_EQ(to_hex(encode(make_frame(MsgType::Done, 7, DonePayload{tip, tip}))),
            "a5 19 07 00 82 e0 04 07 00 78 ec ff ff 84 31 09 00 e0 04 07 00 78 ec ff ff 84 31 09 "
            "00 00 9e 3d");
  EXPECT_EQ(to_hex(encode(make_frame(MsgType::Hello, 1, HelloPayload{}))),
            "a5 02 01 00 01 01 00 00 2b");
}

// Every frame quoted in docs/serial-protocol.md (code-block lines from "host" or "device" with
// their continuation lines, and `a5 ...` in backticks) is a valid frame: a firmware author may
// test against any of them.
TEST(SerialFrame, EveryFrameInTheDocsIsValid) {
  std::ifstream in(CALFREE_DOCS "/serial-protocol.md");
  ASSERT_TRUE(in) << "cannot read " CALFREE_DOCS "/serial-protocol.md";
  auto hex_bytes = [](std::istringstream& words, Bytes& out) {
    std::string w;
    while (words >> w) {
      if (w.size() != 2 || !std::isxdigit(static_cast<unsigned char>(w[0])) ||
          !std::isxdigit(static_cast<unsigned char>(w[1])))
        return false;  // the comment after the frame
      out.push_back(static_cast<std::uint8_t>(std::stoi(w, nullptr, 16)));
    }
    return true;
  };
  std::vector<Bytes> frames;
  std::string line;
  bool in_code = false, open = false;  // a frame that may go on on the next line
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) {
      in_code = !in_code;
      open = false;
      continue;
    }
    if (in_code) {
      std::istringstream words(line);
      std::string first;
      words >> first;
      if (first == "host" || first == "device") {
        frames.emplace_back();
        open = hex_bytes(words, frames.back());
      } else if (open && !line.empty() && line[0] == ' ') {
        std::istringstream again(line);
        open = hex_bytes(again, frames.back());
      } else {
        open = false;
      }
      continue;
    }
    for (std::size_t at = line.find("`a5 "); at != std::string::npos;
         at = line.find("`a5 ", at + 1)) {
      const auto end = line.find('`', at + 1);
      std::istringstream words(line.substr(at + 1, end - at - 1));
      Bytes b;
      if (hex_bytes(words, b)) frames.push_back(b);
    }
  }
  ASSERT_GE(frames.size(), 12u) << "the doc quotes its frames";
  for (const Bytes& b : frames) {
    Frame f;
    EXPECT_EQ(decode(b, &f), DecodeError::Ok) << to_hex(b);
  }
}

TEST(SerialFrame, EncodeDecodeRoundTrip) {
  for (const Frame& f : {move_frame(), make_frame(MsgType::GetPosition, 65535),
                         make_frame(MsgType::Busy, 0), Frame{MsgType::Done, 3, Bytes(64, 0xA5)}}) {
    Frame out;
    ASSERT_EQ(decode(encode(f), &out), DecodeError::Ok);
    EXPECT_EQ(out, f);
  }
}

TEST(SerialFrame, TruncatedFramesAreRejected) {
  const Bytes b = encode(move_frame());
  for (std::size_t n = 0; n < b.size(); ++n)
    EXPECT_EQ(decode(std::span(b).first(n), nullptr), DecodeError::Truncated) << n;
}

TEST(SerialFrame, EverySingleBitFlipIsDetected) {
  const Bytes good = encode(move_frame());
  for (std::size_t i = 0; i < good.size(); ++i)
    for (int bit = 0; bit < 8; ++bit) {
      Bytes b = good;
      b[i] ^= static_cast<std::uint8_t>(1 << bit);
      EXPECT_NE(decode(b, nullptr), DecodeError::Ok) << "byte " << i << " bit " << bit;
    }
}

TEST(SerialFrame, OversizedFramesAreRejected) {
  Bytes b = encode(Frame{MsgType::Done, 1, Bytes(kMaxPayload, 1)});
  EXPECT_EQ(decode(b, nullptr), DecodeError::Ok);
  b[1] = kMaxPayload + 1;
  EXPECT_EQ(decode(b, nullptr), DecodeError::Oversized);
  EXPECT_THROW(encode(Frame{MsgType::Done, 1, Bytes(kMaxPayload + 1, 1)}), std::invalid_argument);
}

TEST(SerialFrame, TrailingBytesAndBadStart) {
  Bytes b = encode(move_frame());
  b.push_back(0);
  EXPECT_EQ(decode(b, nullptr), DecodeError::TrailingBytes);
  b[0] = 0x00;
  EXPECT_EQ(decode(b, nullptr), DecodeError::BadStart);
}

TEST(SerialParser, ByteByByte) {
  FrameParser p;
  const Bytes b = encode(move_frame());
  std::vector<Frame> got;
  for (std::uint8_t byte : b) {
    p.feed(std::span(&byte, 1));
    while (auto e = p.next()) {
      ASSERT_EQ(e->kind, Kind::Frame);
      got.push_back(e->frame);
    }
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], move_frame());
  EXPECT_EQ(p.buffered(), 0u);
}

TEST(SerialParser, ResyncsAfterGarbage) {
  FrameParser p;
  Bytes b = {0x00, 0x13, 0xFF, 0x42};
  const Bytes f1 = encode(move_frame(1)), f2 = encode(make_frame(MsgType::Stop, 2));
  b.insert(b.end(), f1.begin(), f1.end());
  b.insert(b.end(), {0x11, 0x22});
  b.insert(b.end(), f2.begin(), f2.end());
  const auto events = parse_all(p, b);
  const auto frames = frames_of(events);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0], move_frame(1));
  EXPECT_EQ(frames[1].type, MsgType::Stop);
  EXPECT_EQ(p.stats().garbage_bytes, 6u);
  EXPECT_EQ(events.front().kind, Kind::Garbage);
}

TEST(SerialParser, CorruptedFrameThenGoodFrame) {
  FrameParser p;
  Bytes bad = encode(move_frame(1));
  bad[8] ^= 0x10;
  const Bytes good = encode(move_frame(2));
  Bytes b = bad;
  b.insert(b.end(), good.begin(), good.end());
  const auto events = parse_all(p, b);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().kind, Kind::BadCrc);
  const auto frames = frames_of(events);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].seq, 2);
  EXPECT_EQ(p.stats().crc_errors, 1u);
}

TEST(SerialParser, TruncatedFrameThenGoodFrame) {
  // the line cut a frame short; the next frame starts inside the expected length
  FrameParser p;
  const Bytes cut = encode(move_frame(1));
  Bytes b(cut.begin(), cut.begin() + 9);
  const Bytes good = encode(make_frame(MsgType::GetPosition, 2));
  b.insert(b.end(), good.begin(), good.end());
  b.insert(b.end(), good.begin(), good.end());  // enough bytes to finish the false frame
  const auto frames = frames_of(parse_all(p, b));
  ASSERT_GE(frames.size(), 1u);
  EXPECT_EQ(frames.back().seq, 2);
  EXPECT_EQ(frames.back().type, MsgType::GetPosition);
  EXPECT_GE(p.stats().crc_errors, 1u);
}

TEST(SerialParser, OversizedLengthThenGoodFrame) {
  FrameParser p;
  Bytes b = {kStartByte, 200, 0, 0};
  const Bytes good = encode(move_frame(3));
  b.insert(b.end(), good.begin(), good.end());
  const auto events = parse_all(p, b);
  EXPECT_EQ(events.front().kind, Kind::Oversized);
  const auto frames = frames_of(events);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].seq, 3);
  EXPECT_EQ(p.stats().oversized, 1u);
}

TEST(SerialParser, FlushReportsAPartialFrame) {
  FrameParser p;
  const Bytes b = encode(move_frame());
  p.feed(std::span(b).first(6));
  EXPECT_FALSE(p.next());
  const auto e = p.flush();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, Kind::Truncated);
  EXPECT_EQ(e->bytes, 6u);
  EXPECT_FALSE(p.flush());
}

TEST(SerialParser, RandomNoiseBetweenFramesNeverLosesAFrame) {
  std::mt19937_64 rng(42);
  FrameParser p;
  Bytes stream;
  std::vector<Frame> sent;
  for (std::uint16_t i = 1; i <= 200; ++i) {
    const int noise = static_cast<int>(rng() % 20);
    for (int k = 0; k < noise; ++k) {
      auto b = static_cast<std::uint8_t>(rng());
      stream.push_back(b == kStartByte ? 0 : b);
    }
    Frame f{MsgType::Done, i, Bytes(rng() % 30, static_cast<std::uint8_t>(i))};
    const Bytes e = encode(f);
    stream.insert(stream.end(), e.begin(), e.end());
    sent.push_back(f);
  }
  // feed in random chunks
  std::vector<Frame> got;
  for (std::size_t pos = 0; pos < stream.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 40, stream.size() - pos);
    p.feed(std::span(stream).subspan(pos, n));
    pos += n;
    while (auto e = p.next())
      if (e->kind == Kind::Frame) got.push_back(e->frame);
  }
  EXPECT_EQ(got, sent);
  EXPECT_EQ(p.stats().crc_errors, 0u);
}

TEST(SerialPayload, RoundTrips) {
  const MovePayload m{Vec3(-1.234, 1000.5, 0.001), MoveMode::Stream};
  const auto m2 = parse_move(encode_payload(m));
  ASSERT_TRUE(m2);
  EXPECT_TRUE(m2->mm.isApprox(m.mm, 1e-9));
  EXPECT_EQ(m2->mode, MoveMode::Stream);

  const DonePayload d{Vec3(450, 0, 600), Vec3(451, 0, 600), DoneResult::Clamped};
  const auto d2 = parse_done(encode_payload(d));
  ASSERT_TRUE(d2);
  EXPECT_EQ(d2->tip_mm, d.tip_mm);
  EXPECT_EQ(d2->result, DoneResult::Clamped);

  const PositionPayload pos{Vec3(1, 2, 3), true, false, std::vector<double>(7, 0.5)};
  const auto pos2 = parse_position(encode_payload(pos));
  ASSERT_TRUE(pos2);
  EXPECT_EQ(pos2->joints, pos.joints);
  EXPECT_TRUE(pos2->moving);
  EXPECT_FALSE(pos2->faulted);

  const ErrorPayload err{ErrorCode::Unreachable, Vec3(1, 1, 1), "joint 3 limit"};
  const auto err2 = parse_error(encode_payload(err));
  ASSERT_TRUE(err2);
  EXPECT_EQ(err2->code, ErrorCode::Unreachable);
  EXPECT_EQ(err2->text, "joint 3 limit");

  StatusPayload st;
  st.seq = 9;
  st.state = CommandState::Finished;
  st.reply = make_frame(MsgType::Done, 9, d);
  const auto st2 = parse_status(encode_payload(st));
  ASSERT_TRUE(st2);
  ASSERT_TRUE(st2->reply);
  EXPECT_EQ(*st2->reply, *st.reply);

  const HelloAckPayload ack{1, 7, "pa10"};
  const auto ack2 = parse_hello_ack(encode_payload(ack));
  ASSERT_TRUE(ack2);
  EXPECT_EQ(ack2->name, "pa10");
  EXPECT_EQ(ack2->joints, 7);
}

TEST(SerialPayload, RejectsWhatAFrameCannotCarry) {
  EXPECT_THROW(encode_payload(MovePayload{Vec3(NAN, 0, 0)}), std::invalid_argument);
  EXPECT_THROW(encode_payload(MovePayload{Vec3(3e6, 0, 0)}), std::invalid_argument);
  EXPECT_THROW(encode_payload(ErrorPayload{ErrorCode::Busy, Vec3::Zero(), std::string(33, 'x')}),
               std::invalid_argument);
  EXPECT_THROW(encode_payload(PositionPayload{Vec3::Zero(), false, false,
                                              std::vector<double>(kMaxJoints + 1, 0)}),
               std::invalid_argument);
  // wrong sizes and values
  Bytes b = encode_payload(MovePayload{});
  EXPECT_FALSE(parse_move(std::span(b).first(b.size() - 1)));
  b.push_back(0);
  EXPECT_FALSE(parse_move(b));
  b.pop_back();
  b.back() = 7;  // no such mode
  EXPECT_FALSE(parse_move(b));
  EXPECT_FALSE(parse_hello({}));
  EXPECT_FALSE(parse_status(Bytes{1, 0, 9, 0}));  // no such state
}

}  // namespace
}  // namespace calfree::serial
