// Figures (PNG, drawn with PLplot through calfree::plot) and traces (CSV) of the jobs:
//   pretrain: learning_curve.png, coverage.png, fig10_loci.png (the paper's Fig. 10),
//             fig11_J.png (Fig. 11), learning_curve.csv, episode_<pattern>.csv
//   track:    tracking.png, track.csv
// Each writer returns the files it wrote.
#pragma once

#include <calfree/engine/runs.hpp>

#include <string>
#include <vector>

namespace calfree::engine {

std::vector<std::string> write_pretrain_report(const std::string& dir, const PretrainSummary& s,
                                               const Database& db);
std::vector<std::string> write_track_report(const std::string& dir, const TrackSummary& s);
// compare.png: mean J against moves per method (the paper's Fig. 11 with its peers, log scale)
// and the share of targets reached within k moves; compare.csv: one row per method.
std::vector<std::string> write_compare_report(const std::string& dir,
                                              const std::vector<CompareMethod>& methods);
// The per-step trace of one episode: step, time_s, action, x_mm, y_mm, z_mm, complete, J_px, key.
void write_trace_csv(const std::string& path, const std::vector<TraceStep>& trace);

}  // namespace calfree::engine
