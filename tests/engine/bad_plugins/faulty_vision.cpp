// faulty_vision: the projected cameras, misbehaving on purpose at chosen observations, for the
// tests of what the engine does with a vision plugin that fails mid-episode. Test-only
// (NO_INSTALL). Takes projected's keys as well.
//
// Observations are counted over the plugin's life: observations fail_at_observation,
// fail_at_observation + fail_every, ... misbehave as `failure` says:
//   throw         observe() throws std::runtime_error: that episode fails
//   backend       observe() throws BackendError (the camera is gone): the job stops
//   nan           the tip of camera A is reported visible at (NaN, NaN) px
//   out_of_range  the target of camera B is reported visible at (1e6, -1e6) px
// (the last two the SDK's Vision::observe() refuses with a PluginFault: that episode fails)
#include <calfree/plugin.hpp>

#include "projected_vision.hpp"

#include <limits>
#include <stdexcept>
#include <string>

namespace calfree {
namespace {

class FaultyVision final : public Vision {
 public:
  static Schema schema() {
    Schema s = calfree::schema_of<ProjectedVision::Parameters>();
    s.push_back(param::integer("fail_at_observation", 0, "",
                               "first observation that misbehaves (0: none)", 0));
    s.push_back(param::integer("fail_every", 0, "", "then every this many (0: only once)", 0));
    s.push_back(param::text("failure", "throw", "how an observation misbehaves",
                            {"throw", "backend", "nan", "out_of_range"}));
    return s;
  }

  FaultyVision(const Params& p, const VisionContext& c)
      : Vision(c.rig),
        inner_(p, c),
        fail_at_(p.integer("fail_at_observation")),
        every_(p.integer("fail_every")),
        failure_(p.text("failure")) {}

 protected:
  Observation do_observe() override {
    ++count_;
    Observation obs = inner_.observe();
    const bool bad = fail_at_ > 0 && count_ >= fail_at_ &&
                     (count_ == fail_at_ || (every_ > 0 && (count_ - fail_at_) % every_ == 0));
    if (!bad) return obs;
    const std::string where = "observation " + std::to_string(count_);
    if (failure_ == "throw")
      throw std::runtime_error("faulty_vision: " + where + " failed (injected)");
    if (failure_ == "backend")
      throw BackendError("faulty_vision: camera gone at " + where + " (injected)");
    if (failure_ == "nan") {
      obs.cameras[0].tip.visible = true;
      obs.cameras[0].tip.px = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
    } else {
      obs.cameras[1].target.visible = true;
      obs.cameras[1].target.px = Vec2(1e6, -1e6);
    }
    return obs;
  }

 private:
  ProjectedVision inner_;
  std::int64_t fail_at_, every_;
  std::string failure_;
  std::int64_t count_ = 0;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_VISION(calfree::FaultyVision, "faulty_vision", "0.1.0",
                        "test-only projected cameras that throw or report garbage at chosen "
                        "observations")
