// The engine's own config sections and their schemas (plugins declare theirs in the plugin).
// docs/config.md is generated from these and from the plugins' schemas.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/database.hpp>
#include <calfree/environment.hpp>
#include <calfree/params.hpp>
#include <calfree/plugin.hpp>

#include <map>
#include <string>

namespace calfree::engine {

// Section name -> schema, for every engine section (cameras, database, targets, episode, ...).
const std::map<std::string, Schema>& engine_sections();
// The plugin sections: robot, vision, learner, with the kind each holds.
const std::map<std::string, PluginKind>& plugin_sections();

// The checks across keys of an engine section that its schema cannot state (the targets box's
// corners in order, the track's waypoints), making nothing; ConfigError at the key. Setup runs
// them on every section, so `calfree check` refuses what a job would.
void check_engine_section(const std::string& name, const Params& params);
// Builds the camera rig from the validated `cameras` section.
CameraRig make_rig(const Params& cameras);
EpisodeLimits make_limits(const Params& episode);
// How the database answers, from the validated `database` section.
AnswerOptions make_answer_options(const Params& database);

}  // namespace calfree::engine
