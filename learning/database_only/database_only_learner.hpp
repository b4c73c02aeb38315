// database_only: the real-time mode. The database's answer for the view (the exact datum or the
// nearest one in the search area) and up to db_corrections more from where the tip lands, then
// stop; no exploration and no learning; nothing found is a miss. Reaches from the database alone
// for `calfree eval` too (DatabaseReacher).
//
// Config keys, in this order: stop_J, J_unit_px, stop_ball (EndCondition); search_window,
// db_corrections (DatabaseMoves). Defaults, units, ranges and docs: learning/reaching.cpp, or
// `calfree reference`.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/learning/reaching.hpp>
#include <calfree/params.hpp>

namespace calfree {

struct DatabaseOnlyParameters {
  EndCondition end;
  DatabaseMoves moves;
  static Fields<DatabaseOnlyParameters> fields();
};

class DatabaseOnlyLearner final : public Learner, public DatabaseReacher {
 public:
  using Parameters = DatabaseOnlyParameters;
  explicit DatabaseOnlyLearner(const Params& params) : parameters_(load<Parameters>(params)) {}
  explicit DatabaseOnlyLearner(const Parameters& parameters) : parameters_(parameters) {}
  const Parameters& parameters() const { return parameters_; }

 protected:
  EpisodeResult do_run(Environment& env, const Database& db, Rng& rng) override;
  EpisodeResult do_reach(Environment& env, const Database& db, int max_moves) override;
  DatabaseReacher* do_database_reacher() override { return this; }

 private:
  Parameters parameters_;
};

}  // namespace calfree
