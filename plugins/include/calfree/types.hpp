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

// The three plugin kinds (plugin.hpp).
enum class PluginKind : std::uint32_t { Robot = 1, Vision = 2, Learner = 3 };
const char* to_string(PluginKind kind);  // "robot", "vision", "learner"

// Thrown by the SDK's public methods when a plugin breaks its interface's contract: a result
// that is not finite, a marker reported visible outside its image, a move status no enumerator
// names, a sample no image can produce. what() is "KIND plugin PROBLEM", e.g. "vision plugin
// returned the tip of camera A at (nan, nan) px, outside the 320 x 240 image". The engine
// catches it by type: the episode fails and the job goes on (in `calfree track` a vision
// plugin's fault makes that cycle a lost view); unlike BackendError it never stops a job. A
// plugin does not throw it itself.
class PluginFault : public std::runtime_error {
 public:
  PluginFault(PluginKind kind, const std::string& problem);
  PluginKind kind() const { return kind_; }
  // What was wrong, without the "KIND plugin " in front.
  const std::string& problem() const { return problem_; }

 private:
  PluginKind kind_;
  std::string problem_;
};

}  // namespace calfree
