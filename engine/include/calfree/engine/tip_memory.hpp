// The tracking loop's stand-in for a tip marker a camera misses (track.remember_tip).
#pragma once

#include <calfree/vision.hpp>

#include <array>
#include <optional>

namespace calfree::engine {

// The cameras are fixed on the tool (camera.hpp), so the white tip marker stays at one place in
// each image however the arm moves: where a camera last saw it is where it is. Closing in on the
// ball, the marker slips behind it from one camera (the tip reaches past the ball's near side),
// and a loop that took that for a lost view backed off from the ball it had just reached: on
// the rigs of tests/rigs that was 3 to 32 % of the cycles, and most of the tracking error
// (scripts/rigs.sh, docs/answers.md). TipMemory keeps each camera's last tip sighting and puts
// it in for one the camera misses. Image data only: no geometry, no scene.
class TipMemory {
 public:
  // Keeps the tip sightings of `obs` that are visible and fills in, from the last visible one of
  // the same camera, each that is not (none before a camera's first sighting). Returns how many
  // cameras it filled in (0, 1 or 2).
  int fill(Observation& obs) {
    int filled = 0;
    for (std::size_t c = 0; c < 2; ++c) {
      MarkerSighting& tip = obs.cameras[c].tip;
      if (tip.visible) {
        last_[c] = tip;
      } else if (last_[c]) {
        tip = *last_[c];
        ++filled;
      }
    }
    return filled;
  }

 private:
  std::array<std::optional<MarkerSighting>, 2> last_;
};

}  // namespace calfree::engine
