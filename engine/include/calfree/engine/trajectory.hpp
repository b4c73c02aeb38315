// The ball's path while tracking (section `track`: trajectory, speed_mm_s, center_mm,
// radius_mm, from_mm / to_mm, waypoints_mm, seed; docs/config.md). `calfree track` moves a
// simulated ball along it; `calfree twin --ball-path` moves the twin's ball along it, so a run
// over the hardware path sees the same motion.
#pragma once

#include <calfree/params.hpp>
#include <calfree/types.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace calfree::engine {

// The path's keys of section `track` (TrackSection::path).
struct TrajectoryParameters {
  std::string trajectory = "circle";
  double speed_mm_s = 100;
  Vec3 center_mm{750, 0, 600};
  double radius_mm = 100;
  Vec3 from_mm{750, -150, 600};
  Vec3 to_mm{750, 150, 600};
  std::vector<double> waypoints_mm{700, -100, 550, 800, 100, 650, 700, 100, 550};
  std::uint64_t seed = 3;
  static Fields<TrajectoryParameters> fields() {
    using P = TrajectoryParameters;
    using namespace param;
    return {
        one_of("trajectory", &P::trajectory, {"circle", "line", "random_walk", "waypoints"},
               "path of the ball"),
        field("speed_mm_s", &P::speed_mm_s, "mm/s", "speed of the ball along its path", 0, 1e4),
        field("center_mm", &P::center_mm, "mm", "circle centre / random-walk start"),
        field("radius_mm", &P::radius_mm, "mm", "circle radius (in the y-z plane)", 1, 1e4),
        field("from_mm", &P::from_mm, "mm", "line: one end"),
        field("to_mm", &P::to_mm, "mm", "line: the other end"),
        field("waypoints_mm", &P::waypoints_mm, "mm",
              "waypoints: x, y, z of each point in turn, visited in a loop"),
        field("seed", &P::seed, "", "seed of the random walk", 0, 9e15),
    };
  }
};

class Trajectory {
 public:
  // From a validated track section (check_engine_section: waypoints_mm in threes, two or more).
  explicit Trajectory(const TrajectoryParameters& path);
  // The ball at time t (s from the start), `dt` after the previous call (random_walk is a walk:
  // call it once per step, in order).
  Vec3 at(double t, double dt);

 private:
  TrajectoryParameters p_;
  std::vector<Vec3> points_;
  Rng rng_;
  Vec3 walk_, heading_{0, 1, 0};
};

}  // namespace calfree::engine
