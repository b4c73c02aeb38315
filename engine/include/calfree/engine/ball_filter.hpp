// The tracking loop's estimate of the ball's position (engine/src/track.cpp, track.smoothing_s).
#pragma once

#include <calfree/types.hpp>

#include <cmath>

namespace calfree::engine {

// Where the ball is, from the database: the tip plus the cell's move. A cell spans about 10 mm
// around the tip, so this estimate jumps by up to a cell as the ball drifts within one; an
// alpha-beta filter (position and velocity, Benedict-Bordner gains) smooths the jumps without
// lagging a ball that moves at constant speed. Time constant 0: no filter.
class BallFilter {
 public:
  BallFilter(double period_s, double time_constant_s)
      : period_(period_s),
        alpha_(time_constant_s > 0 ? 1 - std::exp(-period_s / time_constant_s) : 1),
        beta_(alpha_ * alpha_ / (2 - alpha_)) {}

  // The next estimate from one database reading; the goal to stream.
  Vec3 update(const Vec3& reading) {
    if (!started_) {
      position_ = reading;
      started_ = true;
      return position_;
    }
    const Vec3 predicted = position_ + velocity_ * period_;
    const Vec3 residual = reading - predicted;
    position_ = predicted + alpha_ * residual;
    velocity_ += (beta_ / period_) * residual;
    return position_;
  }

 private:
  double period_, alpha_, beta_;
  bool started_ = false;
  Vec3 position_ = Vec3::Zero(), velocity_ = Vec3::Zero();
};

}  // namespace calfree::engine
