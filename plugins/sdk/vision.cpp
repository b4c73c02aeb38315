#include <calfree/vision.hpp>

#include "number_text.hpp"

#include <cmath>
#include <string>
#include <utility>

namespace calfree {

namespace {

[[noreturn]] void vision_fault(const std::string& problem) {
  throw PluginFault(PluginKind::Vision, problem);
}

bool size_ok(double v) { return std::isfinite(v) && v >= 0; }

// The contract of vision.hpp for one observation: a visible marker at a finite pixel inside its
// image with a finite, non-negative size; finite times (a frame time may be unknown: NaN).
void check(const Observation& obs, const std::array<CameraModel, 2>& cameras) {
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = cameras[c];
    const CameraView& v = obs.cameras[c];
    for (const auto& [name, m] : {std::pair{"tip", &v.tip}, std::pair{"target", &v.target}}) {
      if (!m->visible) continue;
      const std::string which = std::string("the ") + name + " of camera " + "AB"[c];
      if (!m->px.allFinite() || !cam.in_image(m->px, 0.0))
        vision_fault("returned " + which + " at " + sdk::vector_text(m->px) + " px, outside the " +
                     std::to_string(cam.width) + " x " + std::to_string(cam.height) + " image");
      for (const auto& [key, size] :
           {std::pair{"radius_px", m->radius_px}, std::pair{"area_px", m->area_px}})
        if (!size_ok(size))
          vision_fault("returned " + which + " with " + key + " " + sdk::number_text(size) +
                       ", not a finite size >= 0");
    }
    if (std::isinf(obs.frame_time_s[c]))
      vision_fault(std::string("returned the frame time ") + sdk::number_text(obs.frame_time_s[c]) +
                   " s of camera " + "AB"[c] + ", neither finite nor NaN (unknown)");
  }
  if (!std::isfinite(obs.time_s))
    vision_fault("returned an observation at time " + sdk::number_text(obs.time_s) +
                 " s, not finite");
}

}  // namespace

Vision::Vision(const CameraRig& rig) : cameras_(rig.cameras) {}

Observation Vision::observe() {
  Observation obs = do_observe();
  check(obs, cameras_);
  return obs;
}

std::vector<std::string> unseen_markers(const Observation& obs, bool kinds_only) {
  std::vector<std::string> out;
  for (int c = 0; c < 2; ++c) {
    const CameraView& v = obs.cameras[c];
    for (const auto& [name, s] :
         {std::pair{"tip marker", &v.tip}, std::pair{"target", &v.target}}) {
      if (s->visible) continue;
      const std::string why = s->why.empty() ? "not seen (the vision backend gives no reason)"
                              : kinds_only   ? why_kind(s->why)
                                             : s->why;
      out.push_back(std::string(name) + " in camera " + (c == 0 ? "A " : "B ") + why);
    }
  }
  return out;
}

}  // namespace calfree
