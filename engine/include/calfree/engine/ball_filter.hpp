// The tracking loop's estimate of the ball's position (engine/src/track.cpp, track.smoothing_s).
#pragma once

#include <calfree/types.hpp>

#include <cmath>

namespace calfree::engine {

// Where the ball is, from the database: the tip plus the cell's move. A cell spans about 10 mm
// around the tip, so this estimate jumps by up to a cell as the ball drifts within one; an
// alpha-beta filter (position and velocity, Benedict-Bordner gains) smooths the jumps without
// lagging a ball that moves at constant speed. Time constant 0: no filter.
//
// The gains follow from the time between readings, which the caller passes: over the hardware
// path a cycle lasts as long as the cameras take to deliver (40 ms at 25 fps), not 1 / rate_hz,
// and a filter tuned per reading would then take four times as long to learn the ball's
// velocity (measured over the twin: the tip trailed the ball by 40 mm and lost it).
class BallFilter {
 public:
  explicit BallFilter(double time_constant_s) : time_constant_(time_constant_s) {}

  // The next estimate from one database reading, `dt_s` after the previous one; the goal to
  // stream. A reading no later than the last one (dt_s <= 0) leaves the estimate as it is.
  // After a gap of more than kRestartAfter time constants (the ball was out of view) the
  // filter starts afresh from the reading, at rest: the step from the old estimate to it says
  // where the arm went while it looked for the ball, not how the ball moves, and taken as
  // velocity it ran the goal away from the ball just found again.
  static constexpr double kRestartAfter = 3;
  Vec3 update(const Vec3& reading, double dt_s) {
    if (!started_ || time_constant_ <= 0 || dt_s > kRestartAfter * time_constant_) {
      position_ = reading;
      velocity_ = Vec3::Zero();
      started_ = true;
      return position_;
    }
    if (!(dt_s > 0)) return position_;
    const double alpha = 1 - std::exp(-dt_s / time_constant_);
    const double beta = alpha * alpha / (2 - alpha);  // Benedict-Bordner
    const Vec3 predicted = position_ + velocity_ * dt_s;
    const Vec3 residual = reading - predicted;
    position_ = predicted + alpha * residual;
    velocity_ += (beta / dt_s) * residual;
    return position_;
  }

  bool started() const { return started_; }
  // Where the ball will be `dt_s` after the last reading, at the estimated velocity.
  Vec3 predict(double dt_s) const { return position_ + velocity_ * dt_s; }

 private:
  double time_constant_;
  bool started_ = false;
  Vec3 position_ = Vec3::Zero(), velocity_ = Vec3::Zero();
};

}  // namespace calfree::engine
