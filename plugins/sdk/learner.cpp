#include <calfree/learner.hpp>

#include "number_text.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace calfree {

const char* to_string(Pattern pattern) {
  switch (pattern) {
    case Pattern::Hit:
      return "hit";
    case Pattern::Neighbour:
      return "neighbour";
    case Pattern::Cold:
      return "cold";
    case Pattern::Miss:
      return "miss";
  }
  return "?";
}

namespace {

[[noreturn]] void learner_fault(const std::string& problem) {
  throw PluginFault(PluginKind::Learner, problem);
}

// A px or mm figure the learner may not know: NaN, else finite and >= 0.
void check_unknown_or_size(const std::string& field, double v) {
  if (!std::isnan(v) && !(std::isfinite(v) && v >= 0))
    learner_fault("returned " + field + " " + sdk::number_text(v) +
                  ", neither a finite number >= 0 nor NaN (unknown)");
}

// One sample of the result: what the database would merge.
void check(const Sample& s, std::size_t index, GridSize grid) {
  const std::string which = "sample " + std::to_string(index);
  if (!s.deviation_mm.allFinite())
    learner_fault("returned " + which + " with the deviation " + sdk::vector_text(s.deviation_mm) +
                  " mm, not finite");
  if (!std::isfinite(s.final_J) || s.final_J < 0)
    learner_fault("returned " + which + " with final_J " + sdk::number_text(s.final_J) +
                  " px, not a finite J >= 0");
  if (s.has_offsets && !s.offsets_px.allFinite())
    learner_fault("returned " + which + " with offsets_px that are not finite");
  // the target at most an image away from the tip: |cells| <= the grid's across and down
  const Key& k = s.key;
  if (std::abs(k.ax) > grid.cols || std::abs(k.bx) > grid.cols || std::abs(k.ay) > grid.rows ||
      std::abs(k.by) > grid.rows)
    learner_fault("returned " + which + " with the key " + key_text(k) + ", which no image of a " +
                  std::to_string(grid.rows) + " x " + std::to_string(grid.cols) + " grid gives");
}

// The contract of learner.hpp for one episode's result.
void check(const EpisodeResult& r, GridSize grid) {
  if (std::string_view(to_string(r.pattern)) == "?")
    learner_fault("returned pattern " + std::to_string(static_cast<int>(r.pattern)) +
                  ", which no Pattern names");
  if (!r.deviation_mm.allFinite())
    learner_fault("returned the deviation " + sdk::vector_text(r.deviation_mm) + " mm, not finite");
  for (const auto& [field, v] :
       {std::pair{"final_J", r.final_J}, std::pair{"tip_error_mm", r.tip_error_mm},
        std::pair{"first_move.J", r.first_move.J},
        std::pair{"first_move.tip_error_mm", r.first_move.tip_error_mm}})
    check_unknown_or_size(field, v);
  if (r.db_moves < 0 || r.db_moves_limited < 0 || r.db_moves_limited > r.db_moves)
    learner_fault("returned db_moves " + std::to_string(r.db_moves) + " and db_moves_limited " +
                  std::to_string(r.db_moves_limited) +
                  ": counts are >= 0 and the limited ones at most db_moves");
  for (std::size_t i = 0; i < r.samples.size(); ++i) check(r.samples[i], i, grid);
}

// A goal a streaming optimiser hands the tracking loop.
Vec3 checked_goal(const Vec3& goal, const char* method) {
  if (!goal.allFinite())
    learner_fault(std::string("StreamingOptimiser::") + method + " returned the goal " +
                  sdk::vector_text(goal) + " mm, not finite");
  return goal;
}

}  // namespace

EpisodeResult Learner::run(Environment& env, const Database& db, Rng& rng) {
  EpisodeResult r = do_run(env, db, rng);
  check(r, env.grid().size());
  return r;
}

EpisodeResult DatabaseReacher::reach(Environment& env, const Database& db, int max_moves) {
  if (max_moves < 1)
    throw std::invalid_argument("DatabaseReacher::reach: max_moves " + std::to_string(max_moves) +
                                ", needs at least 1");
  EpisodeResult r = do_reach(env, db, max_moves);
  check(r, env.grid().size());
  if (!r.samples.empty())
    learner_fault("DatabaseReacher::reach returned " + std::to_string(r.samples.size()) +
                  " samples: reaching from the database learns nothing");
  if (r.db_moves > max_moves)
    learner_fault("DatabaseReacher::reach made " + std::to_string(r.db_moves) +
                  " database moves, more than the " + std::to_string(max_moves) + " asked for");
  return r;
}

Vec3 StreamingOptimiser::start(const Vec3& tip_mm, double J, double now_s) {
  return checked_goal(do_start(tip_mm, J, now_s), "start");
}

std::optional<Vec3> StreamingOptimiser::step(const Vec3& tip_mm, double J, double now_s) {
  std::optional<Vec3> goal = do_step(tip_mm, J, now_s);
  if (goal) checked_goal(*goal, "step");
  return goal;
}

}  // namespace calfree
