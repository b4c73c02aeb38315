#include <calfree/engine/plot.hpp>
#include <calfree/engine/report.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

namespace fs = std::filesystem;

namespace calfree::engine {
namespace {

std::string join(const std::string& dir, const std::string& name) {
  fs::create_directories(dir);
  return (fs::path(dir) / name).string();
}

// Series colours by pattern, as in the paper's Fig. 10: blue hit, green neighbour, red cold.
int pattern_colour(Pattern p) {
  switch (p) {
    case Pattern::Hit:
      return 0;  // blue
    case Pattern::Neighbour:
      return 2;  // bluish green
    case Pattern::Cold:
      return 1;  // vermillion
    case Pattern::Miss:
      return 6;
  }
  return 6;
}

plot::Panel panel(std::string title, std::string xlabel, std::string ylabel,
                  std::vector<plot::Series> series = {}) {
  plot::Panel p;
  p.title = std::move(title);
  p.xlabel = std::move(xlabel);
  p.ylabel = std::move(ylabel);
  p.series = std::move(series);
  return p;
}

}  // namespace

void write_trace_csv(const std::string& path, const std::vector<TraceStep>& trace) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write trace");
  out << "step,time_s,action,x_mm,y_mm,z_mm,complete,J_px,ax,ay,bx,by\n";
  char buf[256];
  for (const auto& s : trace) {
    std::snprintf(buf, sizeof buf, "%d,%.4f,%s,%.3f,%.3f,%.3f,%d,%.3f,%d,%d,%d,%d\n", s.index,
                  s.time_s, s.action.c_str(), s.tip_mm.x(), s.tip_mm.y(), s.tip_mm.z(),
                  s.complete ? 1 : 0, s.complete ? s.J : std::nan(""), s.key.ax, s.key.ay, s.key.bx,
                  s.key.by);
    out << buf;
  }
}

std::vector<std::string> write_pretrain_report(const std::string& dir, const PretrainSummary& s,
                                               const Database& db) {
  std::vector<std::string> files;
  // learning curve: per batch, share of hits and mean moves
  {
    const std::string csv = join(dir, "learning_curve.csv");
    std::ofstream out(csv);
    out << "episodes,hit,neighbour,cold,failed,success,mean_moves,cells\n";
    plot::Series hit{"hit share (batch)", {}, {}, plot::Series::Style::LinePoints, 0};
    plot::Series nbr{"neighbour share", {}, {}, plot::Series::Style::LinePoints, 2};
    plot::Series moves{"mean moves per episode", {}, {}, plot::Series::Style::LinePoints, 1};
    plot::Series cells{"filled cells", {}, {}, plot::Series::Style::Line, 4};
    std::int64_t prev = s.curve.empty() ? 0 : s.curve.front().end;
    for (std::size_t i = 0; i < s.curve.size(); ++i) {
      const BatchStats& b = s.curve[i];
      const int n = b.hit + b.neighbour + b.cold + b.miss;
      out << b.end << "," << b.hit << "," << b.neighbour << "," << b.cold << "," << b.failed << ","
          << b.success << "," << b.mean_moves << "," << b.cells << "\n";
      if (n == 0) continue;
      hit.x.push_back(static_cast<double>(b.end));
      hit.y.push_back(static_cast<double>(b.hit) / n);
      nbr.x.push_back(static_cast<double>(b.end));
      nbr.y.push_back(static_cast<double>(b.neighbour) / n);
      moves.x.push_back(static_cast<double>(b.end));
      moves.y.push_back(b.mean_moves);
      cells.x.push_back(static_cast<double>(b.end));
      cells.y.push_back(static_cast<double>(b.cells));
      prev = b.end;
    }
    (void)prev;
    files.push_back(csv);
    plot::Panel shares =
        panel("Learning curve: movement patterns", "episodes", "share of the batch", {hit, nbr});
    shares.yrange = std::make_pair(0.0, 1.0);
    plot::Panel cost = panel("Learning curve: moves and database size", "episodes", "moves / cells",
                             {moves, cells});
    cost.log_y = true;
    const std::string png = join(dir, "learning_curve.png");
    plot::write_png(png, {shares, cost}, 1200, 500);
    files.push_back(png);
  }
  // coverage: how many keys are filled for each cell of camera A (summed over camera B)
  {
    const GridSize g = db.grid();
    std::map<std::pair<int, int>, double> count;
    int lo_x = 0, hi_x = 0, lo_y = 0, hi_y = 0;
    for (const auto& [k, c] : db.sorted()) {
      count[{k.ax, k.ay}] += 1;
      lo_x = std::min(lo_x, k.ax), hi_x = std::max(hi_x, k.ax);
      lo_y = std::min(lo_y, k.ay), hi_y = std::max(hi_y, k.ay);
    }
    plot::Heatmap map;
    map.title = "Database coverage (" + std::to_string(db.size()) + " cells, " +
                std::to_string(g.rows) + " x " + std::to_string(g.cols) + " grid)";
    map.xlabel = "camera A cell x (relative to the tip)";
    map.ylabel = "camera A cell y (relative to the tip)";
    map.colorbar_label = "filled keys (over camera B cells)";
    map.cols = hi_x - lo_x + 1;
    map.rows = hi_y - lo_y + 1;
    map.x0 = lo_x - 0.5;
    map.y0 = lo_y - 0.5;
    map.values.assign(static_cast<std::size_t>(map.cols * map.rows), std::nan(""));
    for (const auto& [xy, n] : count)
      map.values[static_cast<std::size_t>((xy.second - lo_y) * map.cols + (xy.first - lo_x))] = n;
    const std::string png = join(dir, "coverage.png");
    plot::write_heatmap_png(png, map);
    files.push_back(png);
  }
  // the paper's Fig. 10 (tip loci) and Fig. 11 (J against step) for one episode of each pattern
  {
    plot::Panel xz = panel("Locus of the tip: X-Z plane", "X (mm)", "Z (mm)");
    plot::Panel yz = panel("Locus of the tip: Y-Z plane", "Y (mm)", "Z (mm)");
    char jlabel[96];
    if (s.J_unit_px == 1)
      std::snprintf(jlabel, sizeof jlabel, "J = d1 + d2 (px)");
    else
      std::snprintf(jlabel, sizeof jlabel, "J = d1 + d2 (units of %g px)", s.J_unit_px);
    plot::Panel j = panel("Change of the evaluation function", "step", jlabel);
    int last_step = 0;
    xz.equal_axes = yz.equal_axes = true;
    for (const auto& e : s.examples) {
      const std::string name = to_string(e.result.pattern);
      const int colour = pattern_colour(e.result.pattern);
      // the legend says how many moves were the database's (the first and its corrections)
      const std::string label = e.result.db_moves > 0
                                    ? name + " (" + std::to_string(e.result.db_moves) +
                                          " database move" + (e.result.db_moves == 1 ? "" : "s") +
                                          ", " + std::to_string(e.result.moves) + " in all)"
                                    : name + " (" + std::to_string(e.result.moves) + " moves)";
      plot::Series a{label, {}, {}, plot::Series::Style::LinePoints, colour};
      plot::Series b = a, c = a;
      for (const auto& st : e.trace) {
        a.x.push_back(st.tip_mm.x());
        a.y.push_back(st.tip_mm.z());
        b.x.push_back(st.tip_mm.y());
        b.y.push_back(st.tip_mm.z());
        c.x.push_back(st.index);
        c.y.push_back(st.complete ? st.J / s.J_unit_px : std::nan(""));
        last_step = std::max(last_step, st.index);
      }
      xz.series.push_back(a);
      yz.series.push_back(b);
      j.series.push_back(c);
      if (e.target) {
        xz.series.push_back(
            {"", {e.target->x()}, {e.target->z()}, plot::Series::Style::Points, colour});
        yz.series.push_back(
            {"", {e.target->y()}, {e.target->z()}, plot::Series::Style::Points, colour});
      }
      const std::string csv = join(dir, "episode_" + name + ".csv");
      write_trace_csv(csv, e.trace);
      files.push_back(csv);
    }
    if (std::isfinite(s.stop_J)) {
      char label[64];
      std::snprintf(label, sizeof label, "end condition J < %g", s.stop_J);
      j.series.push_back({label,
                          {0.0, static_cast<double>(last_step)},
                          {s.stop_J, s.stop_J},
                          plot::Series::Style::Line,
                          3});
    }
    const std::string loci = join(dir, "fig10_loci.png");
    plot::write_png(loci, {xz, yz}, 1200, 550);
    files.push_back(loci);
    const std::string jpng = join(dir, "fig11_J.png");
    plot::write_png(jpng, {j}, 800, 500);
    files.push_back(jpng);
  }
  return files;
}

std::vector<std::string> write_track_report(const std::string& dir, const TrackSummary& s) {
  std::vector<std::string> files;
  const std::string csv = join(dir, "track.csv");
  std::ofstream out(csv);
  out << "time_s,tip_x_mm,tip_y_mm,tip_z_mm,ball_x_mm,ball_y_mm,ball_z_mm,error_mm,J_px,lookup\n";
  plot::Series err{"tip-to-ball error", {}, {}, plot::Series::Style::Line, 1};
  plot::Series J{"J = d1 + d2", {}, {}, plot::Series::Style::Line, 0};
  plot::Series ty{"tip", {}, {}, plot::Series::Style::Line, 0};
  plot::Series by{"ball", {}, {}, plot::Series::Style::Line, 1};
  char buf[320];
  for (const auto& t : s.samples) {
    std::snprintf(buf, sizeof buf, "%.4f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%c\n", t.time_s,
                  t.tip_mm.x(), t.tip_mm.y(), t.tip_mm.z(), t.ball_mm.x(), t.ball_mm.y(),
                  t.ball_mm.z(), t.error_mm, t.J, t.lookup);
    out << buf;
    err.x.push_back(t.time_s);
    err.y.push_back(t.error_mm);
    J.x.push_back(t.time_s);
    J.y.push_back(t.J);
    ty.x.push_back(t.tip_mm.y());
    ty.y.push_back(t.tip_mm.z());
    by.x.push_back(t.ball_mm.y());
    by.y.push_back(t.ball_mm.z());
  }
  files.push_back(csv);
  char title[160];
  std::snprintf(title, sizeof title, "Tracking a ball at %.0f mm/s: mean error %.1f mm",
                s.speed_mm_s, s.mean_error_mm);
  plot::Panel e = panel(title, "robot time (s)", "mm", {err});
  plot::Panel j = panel("Evaluation function while tracking", "robot time (s)", "px", {J});
  plot::Panel path = panel("Paths in the Y-Z plane", "Y (mm)", "Z (mm)", {by, ty});
  path.equal_axes = true;
  const std::string png = join(dir, "tracking.png");
  plot::write_png(png, {e, j, path}, 1500, 480);
  files.push_back(png);
  return files;
}

std::vector<std::string> write_compare_report(const std::string& dir,
                                              const std::vector<CompareMethod>& methods) {
  std::vector<std::string> files;
  const std::string csv = join(dir, "compare.csv");
  std::ofstream out(csv);
  out << "method,targets,success_rate,median_moves,p95_moves,median_observations,"
         "mean_first_tip_error_mm,mean_final_tip_error_mm,wall_s\n";
  plot::Panel J = panel("Evaluation function J = d1 + d2 (mean over the targets)",
                        "moves (observations after the start)", "J (px)");
  J.log_y = true;
  plot::Panel reached = panel("Targets reached", "moves", "share of the targets");
  reached.yrange = std::pair{0.0, 1.0};
  int colour = 0;
  for (const CompareMethod& m : methods) {
    char row[512];
    std::snprintf(row, sizeof row, "%s,%lld,%.4f,%.1f,%.1f,%.1f,%.3f,%.3f,%.3f\n", m.name.c_str(),
                  static_cast<long long>(m.n), m.success_rate, m.median_moves, m.p95_moves,
                  m.median_observations, m.mean_first_tip_error_mm, m.mean_final_tip_error_mm,
                  m.wall_s);
    out << row;
    plot::Series j{m.name, {}, {}, plot::Series::Style::Line, colour % 8};
    plot::Series r{m.name, {}, {}, plot::Series::Style::Line, colour % 8};
    ++colour;
    for (std::size_t k = 0; k < m.mean_J_by_move.size() && k <= 150; ++k) {
      j.x.push_back(static_cast<double>(k));
      j.y.push_back(m.mean_J_by_move[k]);
      r.x.push_back(static_cast<double>(k));
      r.y.push_back(m.reached_by_move[k]);
    }
    J.series.push_back(std::move(j));
    reached.series.push_back(std::move(r));
  }
  if (!out.flush()) throw std::runtime_error(csv + ": writing failed");
  files.push_back(csv);
  const std::string png = join(dir, "compare.png");
  plot::write_png(png, {J, reached}, 1400, 560);
  files.push_back(png);
  return files;
}

}  // namespace calfree::engine
