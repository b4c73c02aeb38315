// The plugin loader. Plugins are shared libraries named calfree-NAME.so, found in (in order):
//   1. the folders and files of the config's `plugin_path`,
//   2. the folders in the environment variable CALFREE_PLUGIN_PATH (colon-separated),
//   3. the program's own plugin folder, <program>/../lib/calfree/plugins (the build folder when
//      run from build/bin, the install folder when installed).
// Each file's handshake (calfree_plugin_abi: ABI and SDK version, standard library, sizeof/alignof
// table) is checked before any C++ symbol in it is used, read from the file itself when the
// dynamic linker refuses it; then its manifest (kind, name, factory). Any failure is a
// PluginError whose message is one line naming the file and the cause, C++ symbols demangled.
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
  // A file a folder scan found but could not take: not a shared library, no entry point,
  // another ABI or SDK, a name an earlier file has. It is skipped with one warning; only a config
  // that names it (require()) fails, with `why`.
  struct Skipped {
    std::string file;
    std::string name;  // the manifest's name where it was read, else NAME of calfree-NAME.so
    std::string why;   // the PluginError's message, which starts with the file
  };

  // Scans a folder for calfree-*.so; a folder that does not exist is skipped unless `required`.
  // A file that cannot be loaded is skipped (skipped()), not an error.
  void load_dir(const std::string& dir, bool required = false);
  // Loads one file; a missing or unloadable file is a PluginError.
  void load_file(const std::string& file);
  // Loads the program folder's plugins, then CALFREE_PLUGIN_PATH's, then `config_paths`
  // (already resolved): of two files claiming one name, the one found later is the one blamed.
  void load_default(const std::vector<std::string>& config_paths = {});
  const std::vector<Skipped>& skipped() const { return skipped_; }

  const PluginInfo* find(const std::string& name) const;
  // The plugin of `kind` called `name`, or ConfigError at `where` (wrong kind; unknown name,
  // listing the names of that kind), or PluginError with its reason when a skipped file has
  // that name.
  const PluginInfo& require(PluginKind kind, const std::string& name,
                            const std::string& where) const;
  // All plugins, ordered by kind then name.
  std::vector<const PluginInfo*> list() const;

  // The plugin's own checks of its section (PluginManifest::validate), which make nothing; the
  // factories run them too. Errors as the factories': ConfigError at the key, else PluginError.
  void validate(const PluginInfo& info, const Params& params) const;
  std::unique_ptr<Robot> make_robot(const PluginInfo& info, const Params& params) const;
  std::unique_ptr<Vision> make_vision(const PluginInfo& info, const Params& params,
                                      const VisionContext& context) const;
  std::unique_ptr<Learner> make_learner(const PluginInfo& info, const Params& params) const;

 private:
  // load_file's work; `name` gets the manifest's name once it is read
  void load(const std::string& path, std::string& name);
  std::vector<PluginInfo> plugins_;
  std::vector<Skipped> skipped_;
};

// The folder of the running program (from /proc/self/exe).
std::string program_dir();

}  // namespace calfree::engine
