#include <calfree/robot.hpp>

#include "number_text.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace calfree {

const char* to_string(MoveStatus status) {
  switch (status) {
    case MoveStatus::Reached:
      return "reached";
    case MoveStatus::Clamped:
      return "clamped";
    case MoveStatus::Unreachable:
      return "unreachable";
    case MoveStatus::Timeout:
      return "timeout";
    case MoveStatus::Collision:
      return "collision";
    case MoveStatus::Fault:
      return "fault";
  }
  return "?";
}

namespace {

[[noreturn]] void robot_fault(const std::string& problem) {
  throw PluginFault(PluginKind::Robot, problem);
}

bool known(MoveStatus status) { return std::string_view(to_string(status)) != "?"; }

// What every move (move_by, home) must report: a status MoveStatus names and finite positions.
MoveResult checked(MoveResult r, const char* method) {
  if (!known(r.status))
    robot_fault("returned move status " + std::to_string(static_cast<int>(r.status)) + " from " +
                method + ", which no MoveStatus names");
  for (const auto& [what, v] :
       {std::pair{"tip position", &r.tip_mm}, std::pair{"commanded position", &r.commanded_mm}})
    if (!v->allFinite())
      robot_fault(std::string("returned the ") + what + " " + sdk::vector_text(*v) + " mm from " +
                  method + ", not finite");
  return r;
}

}  // namespace

// The public methods check their input and the backend's results once, for every backend
// (Drake's NVI habit).
RobotState Robot::state() {
  RobotState s = do_state();
  if (!s.tip_mm.allFinite())
    robot_fault("returned the tip position " + sdk::vector_text(s.tip_mm) +
                " mm from state(), not finite");
  for (std::size_t i = 0; i < s.joints.size(); ++i)
    if (!std::isfinite(s.joints[i]))
      robot_fault("returned joint " + std::to_string(i) + " at " + sdk::number_text(s.joints[i]) +
                  " from state(), not finite");
  if (!std::isfinite(s.time_s))
    robot_fault("returned the time " + sdk::number_text(s.time_s) + " s from state(), not finite");
  return s;
}

MoveResult Robot::move_by(const Vec3& delta_mm) {
  if (!delta_mm.allFinite()) throw std::invalid_argument("move_by: delta is not finite");
  return checked(do_move_by(delta_mm), "move_by()");
}

MoveResult Robot::home() { return checked(do_home(), "home()"); }

void Robot::set_goal(const Vec3& tip_mm) {
  if (!tip_mm.allFinite()) throw std::invalid_argument("set_goal: goal is not finite");
  do_set_goal(tip_mm);
}

void Robot::advance(double dt_s) {
  if (!std::isfinite(dt_s))
    throw std::invalid_argument("advance: dt_s " + std::to_string(dt_s) +
                                " is not a finite number of seconds");
  if (dt_s > 0) do_advance(dt_s);  // no time: nothing for the backend to do
}

std::uint64_t episode_seed(std::uint64_t run_seed, std::uint64_t index) {
  // SplitMix64 over the pair: well mixed, stable across platforms and library versions.
  auto mix = [](std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  return mix(mix(run_seed) ^ index);
}

}  // namespace calfree
