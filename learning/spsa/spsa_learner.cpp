#include "spsa_learner.hpp"

namespace calfree {

Fields<SpsaLearnerParameters> SpsaLearnerParameters::fields() {
  using P = SpsaLearnerParameters;
  using namespace param;
  return list<P>(group("", &P::end, EndCondition::fields()),
                 group("", &P::refine, Refinement::fields()),
                 group("spsa.", &P::spsa, SpsaKeys::fields()));
}

EpisodeResult SpsaLearner::do_run(Environment& env, const Database&, Rng& rng) {
  return cold_episode(
      env, parameters_.end, parameters_.refine.learn_visited,
      [&](EpisodeResult& res) { refine_by_spsa(env, rng, parameters_.spsa_options(), res); });
}

std::unique_ptr<StreamingOptimiser> SpsaLearner::do_streaming_optimiser(std::uint64_t seed,
                                                                        double settle_s) const {
  return std::make_unique<StreamingSpsa>(parameters_.spsa_options(), seed, settle_s);
}

}  // namespace calfree
