// checked_learner: a learner whose keys constrain each other ("c_mm must be below step_mm"),
// checked in its validate hook, and whose constructor can be told to fail: the tests of what
// plain `calfree check` runs (validate) and what it must not (the factory). Test-only
// (NO_INSTALL).
#include <calfree/plugin.hpp>

#include <stdexcept>

namespace calfree {
namespace {

class CheckedLearner final : public Learner {
 public:
  static Schema schema() {
    return {
        param::number("step_mm", 10, "mm", "largest step", 0.1, 1000),
        param::number("c_mm", 5, "mm", "perturbation; must be below step_mm", 0.1, 1000),
        param::flag("construct_fails", false, "the constructor throws (checks make nothing)"),
    };
  }

  static void validate(const Params& p) {
    if (p.number("c_mm") >= p.number("step_mm")) p.fail("c_mm", "must be below step_mm");
  }

  explicit CheckedLearner(const Params& p) {
    if (p.flag("construct_fails")) throw std::runtime_error("constructed (check must not)");
  }

 protected:
  EpisodeResult do_run(Environment&, const Database&, Rng&) override { return {}; }
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_LEARNER(calfree::CheckedLearner, "checked_learner", "0.1.0",
                         "a learner with a constraint across its keys, for the check tests")
