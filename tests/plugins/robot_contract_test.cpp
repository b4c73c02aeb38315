// The Robot contract the SDK enforces for every backend: arguments are checked before the
// backend's do_* method runs, and what the backend reports is checked before the engine sees it.
#include <gtest/gtest.h>
#include <calfree/robot.hpp>

#include "plugin_fault.hpp"

#include <stdexcept>

namespace calfree {
namespace {

using test::kInf;
using test::kNaN;
using test::plugin_fault;

// A backend that counts what reaches it and reports what the test sets.
class Counting final : public Robot {
 public:
  int advanced = 0, moved = 0, goals = 0;
  double last_dt = 0;
  RobotState reported_state;
  MoveResult reported_move;

 protected:
  RobotState do_state() override { return reported_state; }
  MoveResult do_move_by(const Vec3&) override { return ++moved, reported_move; }
  void do_set_goal(const Vec3&) override { ++goals; }
  void do_advance(double dt) override { ++advanced, last_dt = dt; }
  MoveResult do_home() override { return reported_move; }
  void do_stop() override {}
};

TEST(RobotContract, NonFiniteArgumentsNeverReachTheBackend) {
  Counting r;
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

TEST(RobotContract, AStateWithANonFiniteNumberIsAPluginFault) {
  Counting r;
  r.reported_state.tip_mm = Vec3(450, 0, 600);
  r.reported_state.joints = {0.5, -1.25};
  r.reported_state.time_s = 2;
  EXPECT_EQ(r.state().tip_mm, Vec3(450, 0, 600));
  auto fault = [&] { return plugin_fault(PluginKind::Robot, [&] { r.state(); }); };
  r.reported_state.tip_mm = Vec3(kNaN, 0, 600);
  EXPECT_EQ(fault(),
            "robot plugin returned the tip position (nan, 0, 600) mm from state(), not finite");
  r.reported_state.tip_mm = Vec3(450, 0, 600);
  r.reported_state.joints[1] = kInf;
  EXPECT_EQ(fault(), "robot plugin returned joint 1 at inf from state(), not finite");
  r.reported_state.joints[1] = 0;
  r.reported_state.time_s = kNaN;
  EXPECT_EQ(fault(), "robot plugin returned the time nan s from state(), not finite");
  // set_goal_by() goes from the checked state: a NaN tip never becomes a goal
  r.reported_state.time_s = 2;
  r.reported_state.tip_mm = Vec3(0, kNaN, 0);
  EXPECT_NE(plugin_fault(PluginKind::Robot, [&] { r.set_goal_by(Vec3(1, 0, 0)); }), "");
  EXPECT_EQ(r.goals, 0);
}

TEST(RobotContract, AMoveResultWithANonFinitePositionOrAnUnknownStatusIsAPluginFault) {
  Counting r;
  r.reported_move = {MoveStatus::Clamped, Vec3(1, 2, 3), Vec3(1, 2, 4), 0, "cut"};
  EXPECT_EQ(r.move_by(Vec3(1, 0, 0)).status, MoveStatus::Clamped);
  EXPECT_EQ(r.home().tip_mm, Vec3(1, 2, 3));
  auto faults = [&] {
    return std::pair{plugin_fault(PluginKind::Robot, [&] { r.move_by(Vec3(1, 0, 0)); }),
                     plugin_fault(PluginKind::Robot, [&] { r.home(); })};
  };
  r.reported_move.tip_mm = Vec3(1, kNaN, 3);
  EXPECT_EQ(faults(), std::pair(std::string("robot plugin returned the tip position (1, nan, 3) mm "
                                            "from move_by(), not finite"),
                                std::string("robot plugin returned the tip position (1, nan, 3) mm "
                                            "from home(), not finite")));
  r.reported_move.tip_mm = Vec3(1, 2, 3);
  r.reported_move.commanded_mm = Vec3(-kInf, 0, 0);
  EXPECT_EQ(faults().first,
            "robot plugin returned the commanded position (-inf, 0, 0) mm from move_by(), not "
            "finite");
  r.reported_move.commanded_mm = Vec3(1, 2, 4);
  r.reported_move.status = static_cast<MoveStatus>(42);
  EXPECT_EQ(faults().second,
            "robot plugin returned move status 42 from home(), which no MoveStatus names");
  // a fault the arm reports is a status, not a PluginFault
  r.reported_move.status = MoveStatus::Fault;
  EXPECT_EQ(faults(), std::pair(std::string(), std::string()));
}

}  // namespace
}  // namespace calfree
