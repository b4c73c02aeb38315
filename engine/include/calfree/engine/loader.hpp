// The plugin loader. Plugins are shared libraries named calfree-NAME.so, found in (in order):
//   1. the folders and files of the config's `plugin_path`,
//   2. the folders in the environment variable CALFREE_PLUGIN_PATH (colon-separated),
//   3. the program's own plugin folder, <program>/../lib/calfree/plugins (the build folder when
//      run from build/bin, the install folder when installed).
// Each file is opened and its manifest checked (entry point, ABI version, sizeof/alignof
// handshake, kind, name, factory) before anything else in it is called. Any failure is a
// PluginError whose message is one line naming the file and the cause.
#pragma once

#include <calfree/plugin.hpp>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace calfree::engine {

class PluginError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PluginInfo {
  PluginKind kind;
  std::string name;
  std::string version;
  std::string description;
  std::string file;  // canonical path of the shared library
  const PluginManifest* manifest = nullptr;
  Schema schema() const { return manifest->schema(); }
};

class PluginRegistry {
 public:
  // Scans a folder for calfree-*.so; a folder that does not exist is skipped unless `required`.
  void load_dir(const std::string& dir, bool required = false);
  // Loads one file; a missing file is an error.
  void load_file(const std::string& file);
  // Loads from `config_paths` (already resolved), CALFREE_PLUGIN_PATH and the program folder.
  void load_default(const std::vector<std::string>& config_paths = {});

  const PluginInfo* find(const std::string& name) const;
  // The plugin of `kind` called `name`, or ConfigError at `where` (wrong kind; unknown name,
  // listing the names of that kind).
  const PluginInfo& require(PluginKind kind, const std::string& name,
                            const std::string& where) const;
  // All plugins, ordered by kind then name.
  std::vector<const PluginInfo*> list() const;

  std::unique_ptr<Robot> make_robot(const PluginInfo& info, const Params& params) const;
  std::unique_ptr<Vision> make_vision(const PluginInfo& info, const Params& params,
                                      const VisionContext& context) const;
  std::unique_ptr<Learner> make_learner(const PluginInfo& info, const Params& params) const;

 private:
  std::vector<PluginInfo> plugins_;
};

// The folder of the running program (from /proc/self/exe).
std::string program_dir();

}  // namespace calfree::engine
