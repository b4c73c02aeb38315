#include <calfree/vision.hpp>

namespace calfree {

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
