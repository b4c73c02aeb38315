// What `calfree db stats | export | merge` do, as functions: each has a text form and a JSON
// form (nlohmann::json), so the command line stays a thin shell around them.
#pragma once

#include <calfree/database.hpp>
#include <calfree/learning/database_file.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <ostream>
#include <string>

namespace calfree {

struct DatabaseStats {
  std::string path;  // empty for an in-memory table
  int schema_version = kDatabaseSchemaVersion;
  GridSize grid;
  std::string fingerprint;
  MetaValues meta;  // free meta values (episodes_done, run_seed, ...)

  std::int64_t cells = 0;
  std::int64_t samples = 0;
  std::int64_t key_space = 0;  // Database::key_space()
  double coverage = 0;         // cells / key_space
  std::int64_t samples_per_cell_max = 0;
  // Spread: the per-cell standard deviation of the samples, |(sx, sy, sz)| in mm, over the cells
  // holding at least two samples (cells_with_spread of them). 0 when there are none.
  std::int64_t cells_with_spread = 0;
  double spread_mean_mm = 0;
  double spread_median_mm = 0;
  double spread_max_mm = 0;
  // Best final J of the cells, px: median and largest.
  double best_J_median_px = 0;
  double best_J_max_px = 0;
  // Largest |mean deviation| of any cell, mm (how far the table sends the arm).
  double deviation_max_mm = 0;
};

DatabaseStats database_stats(const Database& db);
// Stats of a file, with its path, fingerprint and meta values.
DatabaseStats database_stats(const DatabaseFile& file);
nlohmann::json to_json(const DatabaseStats& stats);
// Human-readable, a few aligned lines.
std::string to_text(const DatabaseStats& stats);

// One row per cell, in key order, fixed formatting (6 decimals), so two equal databases export
// byte-identical text. Header:
//   ax,ay,bx,by,dx_mm,dy_mm,dz_mm,sx_mm,sy_mm,sz_mm,count,best_J_px,updated
// (s* = per-axis standard deviation of the cell's samples).
void write_csv(const Database& db, std::ostream& out);
// The same rows as a JSON array of objects with those field names.
nlohmann::json cells_json(const Database& db);

struct MergeSummary {
  std::string a, b, out;
  std::int64_t cells_a = 0, cells_b = 0;
  std::int64_t shared = 0;  // keys filled in both
  std::int64_t cells_out = 0, samples_out = 0;
};
// Merges the databases at `a` and `b` (weighted by counts) into a new file `out`, created
// atomically. Refuses (DatabaseRefused) inputs that do not open, inputs of different grids or
// fingerprints, and an existing `out`. The new file's meta records "merged_from".
MergeSummary merge_files(const std::string& a, const std::string& b, const std::string& out);
nlohmann::json to_json(const MergeSummary& summary);
std::string to_text(const MergeSummary& summary);

}  // namespace calfree
