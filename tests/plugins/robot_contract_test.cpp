// The Robot contract the SDK enforces for every backend: arguments are checked before the
// backend's do_* method runs.
#include <gtest/gtest.h>
#include <calfree/robot.hpp>

#include <limits>
#include <stdexcept>

namespace calfree {
namespace {

// A backend that counts what reaches it.
class Counting final : public Robot {
 public:
  int advanced = 0, moved = 0, goals = 0;
  double last_dt = 0;

 protected:
  RobotState do_state() override { return {}; }
  MoveResult do_move_by(const Vec3&) override { return ++moved, MoveResult{}; }
  void do_set_goal(const Vec3&) override { ++goals; }
  void do_advance(double dt) override { ++advanced, last_dt = dt; }
  MoveResult do_home() override { return {}; }
  void do_stop() override {}
};

TEST(RobotContract, NonFiniteArgumentsNeverReachTheBackend) {
  Counting r;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (const double dt : {kNaN, kInf, -kInf}) EXPECT_THROW(r.advance(dt), std::invalid_argument);
  EXPECT_THROW(r.move_by(Vec3(kNaN, 0, 0)), std::invalid_argument);
  EXPECT_THROW(r.set_goal(Vec3(0, kInf, 0)), std::invalid_argument);
  EXPECT_EQ(r.advanced + r.moved + r.goals, 0);
}

TEST(RobotContract, NoTimeStepDoesNotCallTheBackend) {
  Counting r;
  r.advance(0);
  r.advance(-0.01);
  EXPECT_EQ(r.advanced, 0);
  r.advance(0.01);
  EXPECT_EQ(r.advanced, 1);
  EXPECT_EQ(r.last_dt, 0.01);
}

}  // namespace
}  // namespace calfree
