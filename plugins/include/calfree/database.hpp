// The database of the paper (Table I): for each key (the target's grid cell in camera A and in
// camera B) the 3-D move of the tip, in mm in the robot base frame, that brings the tip onto the
// target. Held in memory for constant-time lookups; stored on disk by DatabaseFile
// (database_file.hpp, outside the SDK: the engine loads and stores it).
//
// Units: moves mm in the robot base frame, image offsets and J px, keys and distances in cells.
// Threading: the const members may run in many threads at once (pretraining's workers all read
// one batch's table); add(), merge(), put() and set_answer_options() need it to themselves.
// Nothing blocks; nothing is written to disk here. Learners get it const: they read, the engine
// merges what they return (learner.hpp).
#pragma once

#include <calfree/camera.hpp>
#include <calfree/types.hpp>

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

namespace calfree {

// One learned datum: the target of `key` was reached by moving the tip by `deviation_mm`.
struct Sample {
  Key key;
  Vec3 deviation_mm = Vec3::Zero();
  double final_J = 0;  // px, J when the episode ended
  // The continuous image offsets the key was taken from (Observation::offsets_px(), px). Only a
  // sample that has them feeds its cell's affine model; it still counts in the mean without.
  Vec4 offsets_px = Vec4::Zero();
  bool has_offsets = false;
};

using Mat4 = Eigen::Matrix4d;
using Mat43 = Eigen::Matrix<double, 4, 3>;

struct Cell {
  Vec3 mean_mm = Vec3::Zero();  // mean deviation (dX, dY, dZ), mm
  Vec3 m2 = Vec3::Zero();       // sum of squared differences from the mean (Welford), mm^2
  std::int64_t count = 0;       // samples merged into this cell
  double best_J = 0;            // smallest final J of those samples, px
  std::int64_t updated = 0;     // stamp of the last update (episode number; deterministic)
  // Sufficient statistics of the local affine model, over the fit_count samples that carry image
  // offsets (all samples of schema 2; none of a cell migrated from schema 1). Mergeable exactly
  // (Chan et al.'s pairwise update), so any merge order of the same samples in the same
  // sequence gives the same cell.
  std::int64_t fit_count = 0;
  Vec4 fit_px = Vec4::Zero();    // mean image offsets p, px
  Vec3 fit_mm = Vec3::Zero();    // mean deviation d of those samples, mm
  Mat4 fit_pp = Mat4::Zero();    // sum (p - fit_px)(p - fit_px)^T, px^2
  Mat43 fit_pd = Mat43::Zero();  // sum (p - fit_px)(d - fit_mm)^T, px mm
  // Per-axis standard deviation of the samples, mm (0 for one sample).
  Vec3 spread_mm() const;
};

// Merges `from` into `into` as if its samples had been added after those of `into`: counts add,
// means and co-moments combine exactly (Chan et al.), best_J is the smaller, updated the later.
void merge_cell(Cell& into, const Cell& from);

struct Neighbour {
  Key key;
  Cell cell;
  double distance = 0;  // Euclidean distance in key space, cells (0 = exact)
};

// How a cell answers a query (config `database.answer`, `database.fit_*`).
struct AnswerOptions {
  enum class Mode {
    Mean,   // the paper: the cell's mean deviation
    Affine  // deviation = a + B (p - p_mean), fitted to the cell's samples (and neighbours')
  } mode = Mode::Affine;
  // An affine fit needs at least this many samples; a cell with fewer pools the cells around it
  // (every index within 1, then 2 cells, never beyond the search window) until it has them.
  std::int64_t min_fit_samples = 12;
  // Ridge regularisation lambda of the least-squares fit, px^2: B = C_dp (C_pp + lambda I)^-1
  // with C the per-sample covariances; shrinks B where the samples barely vary in p.
  double ridge_px2 = 1.0;
  // A fit whose regularised C_pp has a condition number above this answers with the mean.
  double max_condition = 1e6;
};

// A database answer for one view.
struct Answer {
  Vec3 deviation_mm = Vec3::Zero();  // the move, mm, base frame
  Key key;                           // the nearest filled cell (the query's own on a hit)
  double distance = 0;               // key distance to it, cells (0 = hit)
  bool affine = false;               // false: a cell mean answered
  std::int64_t samples = 0;          // samples behind the answer
  int cells = 0;                     // cells pooled for it
};

using Mat34 = Eigen::Matrix<double, 3, 4>;
// The slopes B (mm/px) of the regularised least-squares fit d = fit_mm + B (p - fit_px) to a
// cell's (or a pool's) statistics. false when it has fewer than min_fit_samples samples with
// offsets or the fit is ill-conditioned (then the mean answers).
bool fit_affine(const Cell& cell, const AnswerOptions& options, Mat34& slopes);

class Database {
 public:
  explicit Database(GridSize grid = {});

  GridSize grid() const { return grid_; }
  std::size_t size() const { return cells_.size(); }
  std::int64_t samples() const;

  // Exact lookup. nullptr when the key has no datum.
  const Cell* find(const Key& key) const;
  // Nearest filled cell within the search area (the paper's Fig. 8): keys whose every index
  // differs by at most `window` from `key`. Nearest by Euclidean key distance; ties broken by
  // key order, so the answer is deterministic. An exact hit returns distance 0; window <= 0
  // finds exact hits only.
  std::optional<Neighbour> nearest(const Key& key, int window) const;
  // The move for a view with key `key` and image offsets `offsets_px`: nullopt when nearest()
  // finds no cell. Mean mode (or a fit that is not possible): the nearest cell's mean. Affine
  // mode: the local affine model of the key's cell, pooled with its neighbours where it has too
  // few samples, evaluated at offsets_px. Deterministic: pooling follows key order.
  std::optional<Answer> answer(const Key& key, const Vec4& offsets_px, int window) const;

  const AnswerOptions& answer_options() const { return answer_options_; }
  void set_answer_options(const AnswerOptions& options) { answer_options_ = options; }

  // Adds one sample (running mean and spread). Key indices must lie in [-32768, 32767]
  // (std::out_of_range otherwise; real keys are a few cells).
  void add(const Sample& sample, std::int64_t stamp);
  // Merges another database, weighted by counts (means and spreads combine exactly). Throws
  // std::invalid_argument when the grids differ.
  void merge(const Database& other);
  // Replaces a cell wholesale (loading from disk). Same key range as add().
  void put(const Key& key, const Cell& cell);

  // Every cell, in key order.
  std::vector<std::pair<Key, Cell>> sorted() const;
  // Number of keys in the key space: (rows * cols)^2 (a target can sit in any cell of either
  // image relative to the tip).
  std::int64_t key_space() const;

 private:
  // The statistics of `key`'s cell, or of every cell within 1, then 2, ... (at most max_ring) of
  // it until they hold `wanted` samples with offsets; `cells` says how many were merged.
  Cell pooled(const Key& key, int max_ring, std::int64_t wanted, int& cells) const;
  static std::uint64_t pack(const Key& key);
  static Key unpack(std::uint64_t packed);
  GridSize grid_;
  AnswerOptions answer_options_;
  std::unordered_map<std::uint64_t, Cell> cells_;
};

}  // namespace calfree
