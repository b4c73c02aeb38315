// The database of the paper (Table I): for each key (the target's grid cell in camera A and in
// camera B) the 3-D move of the tip, in mm in the robot base frame, that brings the tip onto the
// target. Held in memory for constant-time lookups; stored on disk by DatabaseFile
// (database_file.hpp).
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
};

struct Cell {
  Vec3 mean_mm = Vec3::Zero();  // mean deviation (dX, dY, dZ), mm
  Vec3 m2 = Vec3::Zero();       // sum of squared differences from the mean (Welford), mm^2
  std::int64_t count = 0;       // samples merged into this cell
  double best_J = 0;            // smallest final J of those samples, px
  std::int64_t updated = 0;     // stamp of the last update (episode number; deterministic)
  // Per-axis standard deviation of the samples, mm (0 for one sample).
  Vec3 spread_mm() const;
};

struct Neighbour {
  Key key;
  Cell cell;
  double distance = 0;  // Euclidean distance in key space, cells (0 = exact)
};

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
  static std::uint64_t pack(const Key& key);
  static Key unpack(std::uint64_t packed);
  GridSize grid_;
  std::unordered_map<std::uint64_t, Cell> cells_;
};

}  // namespace calfree
