// The ball's path while tracking (section `track`: trajectory, speed_mm_s, center_mm,
// radius_mm, from_mm / to_mm, waypoints_mm, seed; docs/config.md). `calfree track` moves a
// simulated ball along it; `calfree twin --ball-path` moves the twin's ball along it, so a run
// over the hardware path sees the same motion.
#pragma once

#include <calfree/params.hpp>
#include <calfree/types.hpp>

#include <string>
#include <vector>

namespace calfree::engine {

class Trajectory {
 public:
  // Throws ConfigError for a path the keys cannot make (waypoints_mm not in threes).
  explicit Trajectory(const Params& track);
  // The ball at time t (s from the start), `dt` after the previous call (random_walk is a walk:
  // call it once per step, in order).
  Vec3 at(double t, double dt);

 private:
  std::string kind_;
  double speed_;
  Vec3 center_;
  double radius_;
  std::vector<Vec3> points_;
  Rng rng_;
  Vec3 walk_, heading_{0, 1, 0};
};

}  // namespace calfree::engine
