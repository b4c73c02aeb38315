// Figures as PNG files, drawn with PLplot (Cairo renderer): line/point plots with legends, in
// one or more panels, and heat maps of the database grid.
//
// Every call builds its own PLplot stream and ends it before returning. PLplot keeps global
// state, so calls are serialised by a mutex: any thread may draw at any time. PLplot prints
// nothing; its errors become exceptions.
//
// All text (titles, labels, legend entries) is literal UTF-8.
//
// Colours come from the Okabe-Ito palette (colour-blind safe); `Series::color` picks one of its
// entries by index (see kPalette), -1 takes the next one not used yet in the panel.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace calfree::plot {

struct Rgb {
  std::uint8_t r, g, b;
};
// Series colours in the order auto colours are handed out: blue, vermillion, bluish green,
// reddish purple, orange, sky blue, black, yellow.
inline constexpr std::array<Rgb, 8> kPalette = {{{0, 114, 178},
                                                 {213, 94, 0},
                                                 {0, 158, 115},
                                                 {204, 121, 167},
                                                 {230, 159, 0},
                                                 {86, 180, 233},
                                                 {0, 0, 0},
                                                 {240, 228, 66}}};

struct Series {
  std::string label;         // legend text; series with an empty label stay out of the legend
  std::vector<double> x, y;  // same length; non-finite points are left out (lines break there)
  enum class Style { Line, Points, LinePoints } style = Style::Line;
  int color = -1;  // index into kPalette (taken modulo its size); -1: next unused colour
};

struct Panel {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  bool equal_axes = false;  // same scale on x and y (for tip loci in mm): a range is widened
  std::optional<std::pair<double, double>> xrange, yrange;  // else from the data, 5 % margin
  bool log_y = false;  // log10 axis; points with y <= 0 are left out
};

// Writes a PNG of width x height px with the panels side by side (1 x N) or in `rows` rows
// (filled row by row). Throws std::runtime_error naming the path if it cannot be written, and
// std::invalid_argument for a size < 1, rows < 1, x and y of different lengths or an empty
// range. Empty series are skipped; a panel with no data says "no data" in its middle.
void write_png(const std::string& path, const std::vector<Panel>& panels, int width = 1000,
               int height = 500, int rows = 1);

struct Heatmap {
  std::string title, xlabel, ylabel, colorbar_label;
  int cols = 0, rows = 0;                 // cells
  double x0 = 0, y0 = 0, dx = 1, dy = 1;  // cell (i, j) covers [x0 + i dx, x0 + (i+1) dx) x ...
  // rows * cols, row-major (j * cols + i); NaN = empty cell (drawn white). The colour scale
  // runs from the smallest to the largest finite value (viridis).
  std::vector<double> values;
};

// Writes the heat map with a colour bar. Throws std::runtime_error naming the path if it cannot
// be written, std::invalid_argument if values.size() != rows * cols, a count is negative or a
// cell size is zero or not finite. A map without finite values says "no data".
void write_heatmap_png(const std::string& path, const Heatmap& map, int width = 700,
                       int height = 600);

}  // namespace calfree::plot
