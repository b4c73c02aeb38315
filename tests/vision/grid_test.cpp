// Grid keys (plugins/sdk/camera.cpp): signed cells relative to the tip, x right, y up, cell 0
// spanning half a cell either side of the tip, [-0.5, 0.5) cells; at cell edges and image borders.
#include <gtest/gtest.h>
#include <calfree/camera.hpp>

namespace calfree {
namespace {

using Cell = std::array<int, 2>;

TEST(Grid, CellSizeIsImageOverGrid) {
  const Grid g;  // 320 x 240, 13 rows x 20 cols
  EXPECT_DOUBLE_EQ(g.cell_width(0), 16.0);
  EXPECT_DOUBLE_EQ(g.cell_height(0), 240.0 / 13);
  EXPECT_EQ(g.size().rows, 13);
  EXPECT_EQ(g.size().cols, 20);
}

TEST(Grid, TargetOnTipIsCellZero) {
  const Grid g;
  EXPECT_EQ(g.cell(0, {100.3, 77.7}, {100.3, 77.7}), (Cell{0, 0}));
}

TEST(Grid, SignsAreXRightYUp) {
  const Grid g;
  const Vec2 tip(160, 120);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(3 * 16, 0)), (Cell{3, 0}));
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(-2 * 16, 0)), (Cell{-2, 0}));
  const double ch = 240.0 / 13;
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, -2 * ch)), (Cell{0, 2})) << "above the tip is +y";
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, 4 * ch)), (Cell{0, -4}));
}

TEST(Grid, CellEdgesAreHalfOpen) {
  const Grid g;
  const Vec2 tip(160.25, 0);  // v = 0 keeps the y offsets exact
  const double cw = 16, ch = 240.0 / 13, eps = 1e-9;
  // x: cell 0 is [-8, 8) px from the tip
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(8 - eps * 16, 0))[0], 0);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(8, 0))[0], 1);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(-8, 0))[0], 0);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(-8 - 1e-6, 0))[0], -1);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(1.5 * cw, 0))[0], 2);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(1.5 * cw - 1e-6, 0))[0], 1);
  // y (up = -v): the same rule on -dv
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, -0.5 * ch))[1], 1);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, -0.5 * ch + 1e-6))[1], 0);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, 0.5 * ch))[1], 0);
  EXPECT_EQ(g.cell(0, tip, tip + Vec2(0, 0.5 * ch + 1e-6))[1], -1);
}

TEST(Grid, ImageBordersWithTipAtCentre) {
  const Grid g;
  const Vec2 tip(160, 120);  // image centre
  // a 320 x 240 image spans 10 cells of 16 px left and right of the tip, 6.5 cells up and down;
  // cells are centred on the tip, so an even column count leaves half cells at the left and
  // right borders: the corner pixels land in cells -10..10 across and -6..6 up
  EXPECT_EQ(g.cell(0, tip, {0.5, 0.5}), (Cell{-10, 6}));
  EXPECT_EQ(g.cell(0, tip, {319.5, 239.5}), (Cell{10, -6}));
  EXPECT_EQ(g.cell(0, tip, {0.5, 239.5}), (Cell{-10, -6}));
  EXPECT_EQ(g.cell(0, tip, {319.5, 0.5}), (Cell{10, 6}));
  // the left and right borders are exact cell edges (16 px cells): -10 on the left (cells are
  // [-0.5, 0.5)), 10 on the right
  EXPECT_EQ(g.cell(0, tip, {0, 120})[0], -10);
  EXPECT_EQ(g.cell(0, tip, {320, 120})[0], 10);
}

TEST(Grid, ImageBordersWithTipInACorner) {
  const Grid g;
  const Vec2 tip(0.5, 239.5);  // bottom-left pixel
  // the far corner is a whole image away: 319 px = 19.94 cells, 239 px = 12.95 cells
  EXPECT_EQ(g.cell(0, tip, {319.5, 0.5}), (Cell{20, 13}));
  EXPECT_EQ(g.cell(0, tip, {0.5, 0.5}), (Cell{0, 13}));
}

TEST(Grid, PerCameraSizesAndKey) {
  CameraRig rig;
  rig.cameras[1].width = 640;
  rig.cameras[1].height = 480;
  rig.grid = {10, 16};
  const Grid g(rig);
  EXPECT_DOUBLE_EQ(g.cell_width(0), 20.0);
  EXPECT_DOUBLE_EQ(g.cell_width(1), 40.0);
  EXPECT_DOUBLE_EQ(g.cell_height(1), 48.0);
  const Key k = g.key({100, 100}, {140, 52}, {300, 200}, {220, 296});
  EXPECT_EQ(k, (Key{2, 2, -2, -2}));
}

}  // namespace
}  // namespace calfree
