// spsa: the paper's distance optimisation from scratch in every episode (pattern cold). Stores
// the converged deviation under the start key (and, with learn_visited, one sample per visited
// position). Its streaming optimiser takes the same SPSA iterations one control cycle at a time
// (track.on_miss: learner).
//
// Config keys, in this order: stop_J, J_unit_px, stop_ball (EndCondition); max_iterations,
// learn_visited, length_unit_mm (Refinement); spsa.c_mm, spsa.alpha, spsa.decay, spsa.decay_A,
// spsa.max_step_mm, spsa.on_lost, spsa.max_lost (SpsaKeys). Each key's default, unit, range and
// doc: its field in learning/reaching.cpp and learning/spsa.cpp, or `calfree reference`.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/reaching.hpp>
#include <calfree/params.hpp>

namespace calfree {

struct SpsaLearnerParameters {
  EndCondition end;
  Refinement refine;
  SpsaKeys spsa;
  static Fields<SpsaLearnerParameters> fields();
  SpsaOptions spsa_options() const { return calfree::spsa_options(spsa, end, refine); }
};

class SpsaLearner final : public Learner {
 public:
  using Parameters = SpsaLearnerParameters;
  explicit SpsaLearner(const Params& params) : parameters_(load<Parameters>(params)) {}
  explicit SpsaLearner(const Parameters& parameters) : parameters_(parameters) {}
  const Parameters& parameters() const { return parameters_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;
  std::unique_ptr<StreamingOptimiser> do_streaming_optimiser(std::uint64_t seed,
                                                             double settle_s) const override;

 private:
  Parameters parameters_;
};

}  // namespace calfree
