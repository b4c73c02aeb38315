// How far past the ball the tracking loop aims (track.aim).
#pragma once

#include <calfree/vision.hpp>

#include <algorithm>

namespace calfree::engine {

// The view's image offsets (Observation::offsets_px: target minus tip, A then B, px) as if the
// ball were `aim` of its image radius farther along the line from the tip to it in each camera;
// within a radius of the tip in proportion, so the shift fades to nothing as the ball comes over
// it. A database move ends where its episode met the end condition, short of the ball along the
// way it came; that way is the line from the tip to the ball, in any direction, so a fixed
// shift of the offsets makes up for it for one approach only. A camera whose vision reports no
// ball radius (radius_px 0) gets no shift: there is no length to aim by. Needs obs.complete().
inline Vec4 aimed_past(const Observation& obs, double aim) {
  Vec4 offsets = obs.offsets_px();
  for (int c = 0; c < 2; ++c) {
    const double r = obs.cameras[static_cast<std::size_t>(c)].target.radius_px;
    if (!(r > 0)) continue;
    const Vec2 line = offsets.segment<2>(2 * c);
    offsets.segment<2>(2 * c) += aim * r * line / std::max(line.norm(), r);
  }
  return offsets;
}

}  // namespace calfree::engine
