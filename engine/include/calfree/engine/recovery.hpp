// What the tracking loop streams while a camera has lost the ball (track.on_lost: recover).
#pragma once

#include <calfree/engine/ball_filter.hpp>
#include <calfree/types.hpp>

#include <algorithm>
#include <cstdint>

namespace calfree::engine {

// The ball leaves a view in two ways: the tip comes so close that the white marker or the tool
// hides the ball from a camera (hand-eye cameras look past the tip), or the ball turns faster than
// the arm and slips past the edge of an image. Backing off widens the view in both cases, and
// backing off toward home (where both cameras see the whole target box) needs no knowledge of
// where the cameras are. So: from the filter's last estimate of the ball (the last database
// answer, smoothed), optionally followed along its predicted path for `predict_s`, the goal
// backs off toward home at `backoff_mm_s` and stays at home last; never a standstill while the
// ball is out of view. Following the prediction lost the ball for longer on the rigs of
// tests/rigs (a ball that turns is not where its velocity says), so it is off by default.
class Recovery {
 public:
  struct Options {
    double predict_s = 0;       // s: follow the prediction this long after the last reading
    double backoff_mm_s = 300;  // mm/s: then back off toward home this fast
  };

  Recovery(const Options& options, const Vec3& home_mm) : options_(options), home_(home_mm) {}

  // A cycle with the ball out of a camera, `since_reading_s` after the filter's last reading,
  // the tip at `tip_mm`; the goal to stream. Without a reading ever (an empty database), the
  // back-off starts from where the tip was when the ball went out of view.
  Vec3 lost(const BallFilter& ball, double since_reading_s, const Vec3& tip_mm) {
    if (!lost_) {
      ++losses_;
      lost_ = true;
      lost_at_s_ = since_reading_s;
      tip_at_loss_ = tip_mm;
    }
    const double t = std::max(0.0, since_reading_s);
    const Vec3 from = ball.started() ? ball.predict(std::min(t, options_.predict_s)) : tip_at_loss_;
    const double waited = ball.started() ? t - options_.predict_s : since_reading_s - lost_at_s_;
    const double backed = options_.backoff_mm_s * std::max(0.0, waited);
    const Vec3 to_home = home_ - from;
    const double dist = to_home.norm();
    if (backed >= dist) return home_;
    return from + (backed / dist) * to_home;
  }

  // A cycle with the ball in both cameras: ends a loss (a recovery).
  void seen() {
    if (lost_) ++recoveries_;
    lost_ = false;
  }

  std::int64_t losses() const { return losses_; }          // times the ball went out of view
  std::int64_t recoveries() const { return recoveries_; }  // ... and came back
  bool is_lost() const { return lost_; }

 private:
  Options options_;
  Vec3 home_;
  bool lost_ = false;
  double lost_at_s_ = 0;
  Vec3 tip_at_loss_ = Vec3::Zero();
  std::int64_t losses_ = 0, recoveries_ = 0;
};

}  // namespace calfree::engine
