// Basic value types shared by every part of calfree.
//
// Units: robot space in millimetres in the robot's base frame (z up);
// image space in pixels; angles in radians in code.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>

namespace calfree {

using Vec3 = Eigen::Vector3d;  // mm, robot base frame, unless stated otherwise
using Vec2 = Eigen::Vector2d;  // pixels
// Image offsets of the target from the tip: (x, y) in camera A, then in camera B, px (image axes:
// u right, v down). The continuous counterpart of a database Key.
using Vec4 = Eigen::Vector4d;
using Pose = Eigen::Isometry3d;  // rigid transform; translation in mm

// The one random generator type. Every episode owns one, seeded from (run seed, episode index)
// by episode_seed(); never from a thread id or the clock.
using Rng = std::mt19937_64;

// Deterministic seed of episode `index` of a run seeded with `run_seed` (SplitMix64 mixing).
std::uint64_t episode_seed(std::uint64_t run_seed, std::uint64_t index);

// Thrown for bad configuration. what() is the whole message, starting "FILE:LINE:COL: " when the
// offending value has a place in a file.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown by a backend for a failure of the device or model it drives (a lost serial line, a
// camera that stopped delivering, a broken URDF at run time). Ends the episode or the run.
class BackendError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace calfree
