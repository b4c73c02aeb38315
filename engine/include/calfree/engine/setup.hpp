// Setup: a loaded, validated config with its plugins; it makes Sessions (robot + vision +
// learner), one per worker thread. Everything that can be wrong with a config or a plugin is
// found by Setup::load, before any robot moves.
#pragma once

#include <calfree/engine/config.hpp>
#include <calfree/engine/loader.hpp>
#include <calfree/engine/sections.hpp>
#include <calfree/truth.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace calfree::engine {

struct Session {
  std::unique_ptr<Robot> robot;
  std::unique_ptr<Vision> vision;
  std::unique_ptr<Learner> learner;
  // Off simulation, where the tip and the target really are (section `truth`); null without.
  std::unique_ptr<GroundTruth> truth;
};
// Where a session's error figures come from: "simulation" (the robot's scene), the truth URL,
// or "" (nowhere: hardware without `truth.url`).
std::string truth_source(const Session& session);

class Setup {
 public:
  // Loads `config_path` (empty: the embedded default, configs/sim.yaml) with `sets` overrides,
  // loads the plugins and validates every section. Throws ConfigError or PluginError.
  static std::shared_ptr<const Setup> load(const std::string& config_path,
                                           const std::vector<std::string>& sets = {});
  // Same, from a config already parsed.
  static std::shared_ptr<const Setup> from_config(Config config);

  // Makes a new robot, vision and learner through the plugin factories. Safe to call from
  // several threads at once. Checks the hand-eye condition (both cameras see the tip) where the
  // robot has a scene. Throws ConfigError or PluginError.
  Session make_session() const;
  // Only the robot (commands that just move it). Same checks as make_session().
  std::unique_ptr<Robot> make_robot() const;

  const Config& config() const { return config_; }
  const PluginRegistry& plugins() const { return plugins_; }
  // Validated parameters of a section: robot, vision, learner, or an engine section.
  const Params& params(const std::string& section) const;
  // An engine section as its typed struct (sections.hpp): section<TrackSection>(). Loaded once,
  // with the config: cheap enough for every episode.
  template <typename S>
  const S& section() const {
    return std::get<S>(sections_);
  }
  const PluginInfo& plugin(const std::string& section) const;
  const CameraRig& rig() const { return rig_; }
  // What the database depends on: the camera rig and grid (see docs/config.md).
  std::string fingerprint() const;
  // The fully resolved config, defaults filled in, as YAML.
  std::string resolved_yaml() const;

 private:
  Setup() = default;
  Config config_;
  PluginRegistry plugins_;
  std::map<std::string, Params> params_;
  std::map<std::string, const PluginInfo*> section_plugins_;
  EngineSections sections_;  // the engine sections of params_, loaded
  CameraRig rig_;
};

// The embedded default config (configs/sim.yaml, compiled in).
const std::string& embedded_default_config();

}  // namespace calfree::engine
