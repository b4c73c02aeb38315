#include <calfree/learner.hpp>
#include <calfree/plugin.hpp>
#include <calfree/robot.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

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

const char* to_string(Pattern pattern) {
  switch (pattern) {
    case Pattern::Hit:
      return "hit";
    case Pattern::Neighbour:
      return "neighbour";
    case Pattern::Cold:
      return "cold";
    case Pattern::Miss:
      return "miss";
  }
  return "?";
}

// The public methods check their input once, for every backend (Drake's NVI habit).
MoveResult Robot::move_by(const Vec3& delta_mm) {
  if (!delta_mm.allFinite()) throw std::invalid_argument("move_by: delta is not finite");
  return do_move_by(delta_mm);
}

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
