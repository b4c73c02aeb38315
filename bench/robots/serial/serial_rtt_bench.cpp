// Round-trip time of one command over a pseudo-terminal: the serial driver against the twin's
// SerialDevice backed by the mock robot (so the time is the link's, not the robot's).
//   state()   one get_position / position exchange
//   move_by   move_rel -> busy + done (two reply frames)
//   encode+parse of one frame, without the line
#include <calfree/serial/serial_robot.hpp>
#include <twin_fixture.hpp>

#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>

namespace {

using namespace calfree;

void BM_StateRoundTrip(benchmark::State& st) {
  spdlog::set_level(spdlog::level::warn);
  test::Twin twin;
  serial::SerialRobot::Options o;
  o.port = twin.link.path();
  serial::SerialRobot robot(o);
  for (auto _ : st) benchmark::DoNotOptimize(robot.state());
  st.counters["retransmits"] = static_cast<double>(robot.link_stats().retransmits);
}
BENCHMARK(BM_StateRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_MoveRoundTrip(benchmark::State& st) {
  spdlog::set_level(spdlog::level::warn);
  test::Twin twin;
  serial::SerialRobot::Options o;
  o.port = twin.link.path();
  serial::SerialRobot robot(o);
  double sign = 1;
  for (auto _ : st) {
    benchmark::DoNotOptimize(robot.move_by(Vec3(sign, 0, 0)));
    sign = -sign;
  }
}
BENCHMARK(BM_MoveRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_EncodeParse(benchmark::State& st) {
  serial::FrameParser parser;
  const serial::Frame f = serial::make_frame(
      serial::MsgType::Done, 7,
      serial::DonePayload{Vec3(450, 0, 600), Vec3(450, 0, 600), serial::DoneResult::Reached});
  for (auto _ : st) {
    parser.feed(serial::encode(f));
    benchmark::DoNotOptimize(parser.next());
  }
}
BENCHMARK(BM_EncodeParse);

}  // namespace

BENCHMARK_MAIN();
