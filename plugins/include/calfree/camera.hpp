// The camera pair of the hand-eye system and the image grid of the paper.
//
// Image coordinates: pixel (u, v) with u to the right and v downwards from the top-left corner
// of the image (OpenCV's convention). Grid keys and J are measured relative to the tip's image
// position, with x to the right and y upwards.
//
// Values and pure functions: nothing blocks or does I/O, const members are safe from any
// thread. Lengths mm, angles deg where named _deg, image positions px.
#pragma once

#include <calfree/types.hpp>

#include <array>
#include <optional>
#include <string>

namespace calfree {

// One pinhole camera fixed on the tool. Camera frame: x right, y down, z forward (optical axis).
struct CameraModel {
  int width = 320;                // px
  int height = 240;               // px
  double fov_y_deg = 60;          // vertical field of view, degrees
  Pose mount = Pose::Identity();  // camera frame relative to the robot's mount frame, mm

  double focal_px() const;  // focal length in pixels from fov_y_deg and height
  // Projects a world point given the pose of the mount frame in the world. nullopt when the point
  // is behind the camera (z <= 1 mm).
  std::optional<Vec2> project(const Pose& mount_in_world, const Vec3& world_mm) const;
  bool in_image(const Vec2& px, double margin_px = 0) const;
  // The image edges a box [min, max] (px) reaches past: "left edge", "right edge", "top edge",
  // "bottom edge", or two ("left and top edges"); empty when it is inside the image.
  std::string edges_crossed(const Vec2& min, const Vec2& max) const;
};

// The paper's grid: the image is divided into rows x cols cells (13 x 20).
struct GridSize {
  int rows = 13;
  int cols = 20;
};

struct CameraRig {
  std::array<CameraModel, 2> cameras;  // camera A, camera B
  GridSize grid;
};

// A database key: the target's cell in camera A and camera B, in signed cell indices relative to
// the tip's cell: cells are centred on the tip, so a target within half a cell of the tip is in
// cell (0, 0). x to the right, y upwards.
struct Key {
  int ax = 0, ay = 0, bx = 0, by = 0;
  friend bool operator==(const Key&, const Key&) = default;
  friend auto operator<=>(const Key&, const Key&) = default;
};
// "(ax, ay, bx, by)", for messages.
std::string key_text(const Key& key);

// Maps pixel offsets to keys for one rig. Cell size of camera i = its image size / grid size:
// cols across the width, rows down the height.
class Grid {
 public:
  Grid() : Grid(CameraRig{}) {}
  explicit Grid(const CameraRig& rig);
  // Signed cell (x right, y up) of the target relative to the tip in camera `cam` (0 = A, 1 = B):
  // round((target - tip) / cell size), so cell 0 spans half a cell either side of the tip.
  std::array<int, 2> cell(int cam, const Vec2& tip_px, const Vec2& target_px) const;
  Key key(const Vec2& tip_a, const Vec2& target_a, const Vec2& tip_b, const Vec2& target_b) const;
  // The key of image offsets (target minus tip: A x, A y, B x, B y, px).
  Key key(const Vec4& offsets_px) const;
  double cell_width(int cam) const { return cell_w_[cam]; }
  double cell_height(int cam) const { return cell_h_[cam]; }
  GridSize size() const { return size_; }

 private:
  std::array<double, 2> cell_w_{}, cell_h_{};
  GridSize size_;
};

}  // namespace calfree
