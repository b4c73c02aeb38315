// The `broyden` learner plugin: Broyden uncalibrated visual servoing from the start position
// every episode (pattern cold), storing what it found like spsa. Config keys:
// calfree::learner_schema(Strategy::Broyden) (learning/include/calfree/learning/strategy.hpp).
#include <calfree/learning/strategy.hpp>
#include <calfree/plugin.hpp>

namespace calfree {
namespace {

class BroydenLearner final : public Learner {
 public:
  static Schema schema() { return learner_schema(Strategy::Broyden); }
  explicit BroydenLearner(const Params& params)
      : options_(learner_options(params, Strategy::Broyden)) {}

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override {
    return run_episode(Strategy::Broyden, options_, env, db, rng);
  }

 private:
  LearnerOptions options_;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_LEARNER(calfree::BroydenLearner, "broyden", "1.0.0",
                         "Broyden uncalibrated visual servoing (a 4 x 3 image Jacobian from "
                         "probes or the database, rank-one updates, damped Gauss-Newton steps)")
