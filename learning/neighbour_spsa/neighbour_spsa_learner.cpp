#include "neighbour_spsa_learner.hpp"

namespace calfree {

Fields<NeighbourSpsaParameters> NeighbourSpsaParameters::fields() {
  using P = NeighbourSpsaParameters;
  using namespace param;
  return list<P>(
      group("", &P::end, EndCondition::fields()), group("", &P::moves, DatabaseMoves::fields()),
      group("", &P::refine, Refinement::fields()),
      field("learn_hits", &P::learn_hits, "",
            "also store a sample when a database hit reached the target without refinement (the "
            "paper leaves the database unchanged then)"),
      one_of("optimiser", &P::optimiser,
             {{"spsa", Optimiser::Spsa}, {"broyden", Optimiser::Broyden}},
             "the distance optimiser where the database did not reach: spsa (the paper) or "
             "broyden (uncalibrated visual servoing)"),
      group("broyden.", &P::broyden, BroydenKeys::fields()),
      group("spsa.", &P::spsa, SpsaKeys::fields()));
}

EpisodeResult NeighbourSpsaLearner::do_run(Environment& env, const Database& db, Rng& rng) {
  const Parameters& p = parameters_;
  const EpisodeScope scope(env);
  EpisodeResult res;
  res.pattern = Pattern::Cold;
  const std::optional<View> start = observe_start(env, res);
  if (!start) return scope.finish(res);
  // the database's answer for the start view, and its moves; nothing near: SPSA from here
  int corrections = 0;
  if (const auto answer = db.answer(start->key, start->obs.offsets_px(), p.moves.search_window)) {
    const DatabaseReach reach =
        database_moves(env, db, *start, *answer, p.moves, p.end, false, res);
    if (!reach.ok) return scope.finish(res);
    corrections = reach.corrections;
  }
  // a hit that reached the goal with its single move teaches nothing new (the paper); every other
  // episode refines where the database moves did not reach, and stores what it found
  const bool reached = p.end.met(env.last());
  const bool single_hit = res.pattern == Pattern::Hit && corrections == 0 && reached;
  if (reached)
    res.success = true;
  else if (p.optimiser == Parameters::Optimiser::Broyden)
    refine_by_broyden(env, db, p.broyden_options(),
                      p.broyden.init == BroydenKeys::Init::Database
                          ? std::optional<int>(p.moves.search_window)
                          : std::nullopt,
                      res);
  else
    refine_by_spsa(env, rng, p.spsa_options(), res);
  scope.finish(res);
  if (res.success && (!single_hit || p.learn_hits))
    res.samples = collect_samples(env, scope, *start, res.final_J, p.refine.learn_visited);
  return res;
}

EpisodeResult NeighbourSpsaLearner::do_reach(Environment& env, const Database& db, int max_moves) {
  return reach_from_database(env, db, parameters_.moves.at_most(max_moves), parameters_.end);
}

std::unique_ptr<StreamingOptimiser> NeighbourSpsaLearner::do_streaming_optimiser(
    std::uint64_t seed, double settle_s) const {
  return std::make_unique<StreamingSpsa>(parameters_.spsa_options(), seed, settle_s);
}

}  // namespace calfree
