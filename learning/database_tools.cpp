#include <calfree/learning/database_tools.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <vector>

namespace calfree {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2) return *mid;
  const double hi = *mid;
  const double lo = *std::max_element(v.begin(), mid);
  return 0.5 * (lo + hi);
}

std::string grid_text(GridSize g) { return fmt::format("{} x {}", g.rows, g.cols); }

}  // namespace

DatabaseStats database_stats(const Database& db) {
  DatabaseStats s;
  s.grid = db.grid();
  s.key_space = db.key_space();
  std::vector<double> spreads, best;
  for (const auto& [k, c] : db.sorted()) {
    ++s.cells;
    s.samples += c.count;
    s.samples_per_cell_max = std::max(s.samples_per_cell_max, c.count);
    s.deviation_max_mm = std::max(s.deviation_max_mm, c.mean_mm.norm());
    best.push_back(c.best_J);
    if (c.count >= 2) spreads.push_back(c.spread_mm().norm());
  }
  s.coverage =
      s.key_space > 0 ? static_cast<double>(s.cells) / static_cast<double>(s.key_space) : 0;
  s.cells_with_spread = static_cast<std::int64_t>(spreads.size());
  if (!spreads.empty()) {
    double sum = 0;
    for (double v : spreads) sum += v;  // in key order: the same sum on every run
    s.spread_mean_mm = sum / static_cast<double>(spreads.size());
    s.spread_max_mm = *std::max_element(spreads.begin(), spreads.end());
    s.spread_median_mm = median(spreads);
  }
  if (!best.empty()) {
    s.best_J_max_px = *std::max_element(best.begin(), best.end());
    s.best_J_median_px = median(best);
  }
  return s;
}

DatabaseStats database_stats(const DatabaseFile& file) {
  DatabaseStats s = database_stats(file.load());
  s.path = file.path();
  s.schema_version = file.schema_version();
  s.fingerprint = file.fingerprint();
  s.meta = file.meta();
  return s;
}

nlohmann::json to_json(const DatabaseStats& s) {
  nlohmann::json j;
  j["path"] = s.path;
  j["schema_version"] = s.schema_version;
  j["grid"] = {{"rows", s.grid.rows}, {"cols", s.grid.cols}};
  j["fingerprint"] = s.fingerprint;
  j["meta"] = s.meta;
  j["cells"] = s.cells;
  j["samples"] = s.samples;
  j["key_space"] = s.key_space;
  j["coverage"] = s.coverage;
  j["samples_per_cell_max"] = s.samples_per_cell_max;
  j["spread"] = {{"cells", s.cells_with_spread},
                 {"mean_mm", s.spread_mean_mm},
                 {"median_mm", s.spread_median_mm},
                 {"max_mm", s.spread_max_mm}};
  j["best_J_px"] = {{"median", s.best_J_median_px}, {"max", s.best_J_max_px}};
  j["deviation_max_mm"] = s.deviation_max_mm;
  return j;
}

std::string to_text(const DatabaseStats& s) {
  std::string out;
  if (!s.path.empty()) out += fmt::format("database     {}\n", s.path);
  out += fmt::format("schema       {}\n", s.schema_version);
  out += fmt::format("grid         {}\n", grid_text(s.grid));
  out += fmt::format("fingerprint  {}\n", s.fingerprint.empty() ? "-" : s.fingerprint);
  out += fmt::format("cells        {} of {} keys ({:.4f} %)\n", s.cells, s.key_space,
                     100.0 * s.coverage);
  out +=
      fmt::format("samples      {} (at most {} in one cell)\n", s.samples, s.samples_per_cell_max);
  if (s.cells_with_spread > 0)
    out +=
        fmt::format("spread       mean {:.2f} mm, median {:.2f} mm, max {:.2f} mm over {} cells\n",
                    s.spread_mean_mm, s.spread_median_mm, s.spread_max_mm, s.cells_with_spread);
  else
    out += "spread       - (no cell holds two samples)\n";
  if (s.cells > 0)
    out += fmt::format("best J       median {:.2f} px, max {:.2f} px\n", s.best_J_median_px,
                       s.best_J_max_px);
  for (const auto& [k, v] : s.meta) out += fmt::format("meta         {} = {}\n", k, v);
  return out;
}

namespace {
// The cell's own affine model (without neighbours), with the database's answer options.
std::optional<Mat34> cell_slopes(const Database& db, const Cell& c) {
  Mat34 b;
  if (!fit_affine(c, db.answer_options(), b)) return std::nullopt;
  return b;
}
}  // namespace

void write_csv(const Database& db, std::ostream& out) {
  out << "ax,ay,bx,by,dx_mm,dy_mm,dz_mm,sx_mm,sy_mm,sz_mm,count,best_J_px,updated,fit_count,"
         "p0_px,p1_px,p2_px,p3_px";
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) out << ",b" << i << j << "_mm_px";
  out << "\n";
  for (const auto& [k, c] : db.sorted()) {
    const Vec3 s = c.spread_mm();
    // "+ 0.0" turns -0.0 into 0.0, so equal tables print equal text
    out << fmt::format("{},{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{},{:.6f},{},{}",
                       k.ax, k.ay, k.bx, k.by, c.mean_mm.x() + 0.0, c.mean_mm.y() + 0.0,
                       c.mean_mm.z() + 0.0, s.x(), s.y(), s.z(), c.count, c.best_J + 0.0, c.updated,
                       c.fit_count);
    for (int i = 0; i < 4; ++i) out << fmt::format(",{:.6f}", c.fit_px[i] + 0.0);
    const auto b = cell_slopes(db, c);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) out << (b ? fmt::format(",{:.6f}", (*b)(i, j) + 0.0) : ",");
    out << "\n";
  }
}

nlohmann::json cells_json(const Database& db) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [k, c] : db.sorted()) {
    const Vec3 s = c.spread_mm();
    rows.push_back({{"ax", k.ax},
                    {"ay", k.ay},
                    {"bx", k.bx},
                    {"by", k.by},
                    {"dx_mm", c.mean_mm.x()},
                    {"dy_mm", c.mean_mm.y()},
                    {"dz_mm", c.mean_mm.z()},
                    {"sx_mm", s.x()},
                    {"sy_mm", s.y()},
                    {"sz_mm", s.z()},
                    {"count", c.count},
                    {"best_J_px", c.best_J},
                    {"updated", c.updated},
                    {"fit_count", c.fit_count},
                    {"mean_offsets_px", {c.fit_px[0], c.fit_px[1], c.fit_px[2], c.fit_px[3]}}});
    // the cell's own affine model: slopes of (dx, dy, dz) in the offsets, mm/px (null: none)
    const auto b = cell_slopes(db, c);
    nlohmann::json slopes = nullptr;
    if (b) {
      slopes = nlohmann::json::array();
      for (int i = 0; i < 3; ++i)
        slopes.push_back({(*b)(i, 0), (*b)(i, 1), (*b)(i, 2), (*b)(i, 3)});
    }
    rows.back()["slopes_mm_per_px"] = slopes;
  }
  return rows;
}

MergeSummary merge_files(const std::string& a, const std::string& b, const std::string& out) {
  const DatabaseFile fa = DatabaseFile::open_existing(a);
  const DatabaseFile fb = DatabaseFile::open_existing(b);
  if (fa.grid().rows != fb.grid().rows || fa.grid().cols != fb.grid().cols)
    throw DatabaseRefused(DatabaseRefused::Reason::Grid,
                          b + ": made for a " + grid_text(fb.grid()) + " grid, " + a + " for a " +
                              grid_text(fa.grid()) + " grid; not merged");
  if (fa.fingerprint() != fb.fingerprint())
    throw DatabaseRefused(DatabaseRefused::Reason::Fingerprint,
                          b + ": made with another camera/robot config: fingerprint " +
                              fb.fingerprint() + ", " + a + ": " + fa.fingerprint() +
                              "; not merged");
  Database merged = fa.load();
  const Database db_b = fb.load();
  MergeSummary m;
  m.a = a;
  m.b = b;
  m.out = out;
  m.cells_a = static_cast<std::int64_t>(merged.size());
  m.cells_b = static_cast<std::int64_t>(db_b.size());
  for (const auto& [k, c] : db_b.sorted())
    if (merged.find(k)) ++m.shared;
  merged.merge(db_b);
  m.cells_out = static_cast<std::int64_t>(merged.size());
  m.samples_out = merged.samples();
  DatabaseFile::create(out, fa.grid(), fa.fingerprint(), &merged, {{"merged_from", a + " + " + b}});
  return m;
}

nlohmann::json to_json(const MergeSummary& m) {
  return {{"a", m.a},
          {"b", m.b},
          {"out", m.out},
          {"cells_a", m.cells_a},
          {"cells_b", m.cells_b},
          {"shared", m.shared},
          {"cells", m.cells_out},
          {"samples", m.samples_out}};
}

std::string to_text(const MergeSummary& m) {
  return fmt::format(
      "merged {} ({} cells) and {} ({} cells, {} shared) into {}: {} cells, {} samples\n", m.a,
      m.cells_a, m.b, m.cells_b, m.shared, m.out, m.cells_out, m.samples_out);
}

}  // namespace calfree
