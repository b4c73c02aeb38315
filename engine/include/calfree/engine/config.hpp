// Config files: YAML documents that may include others and be overridden from the command line,
// flattened into dotted keys that remember where each value was written (FILE:LINE:COL), and
// validated section by section against the schemas of the plugins and of the engine.
//
// Top level of a config:
//   include: base.yaml      # or a list; paths relative to this file; this file's keys override
//   plugin_path: [dir, ...] # extra plugin folders or files, relative to this file
//   robot:   {plugin: NAME, ...keys of that plugin}
//   vision:  {plugin: NAME, ...}
//   learner: {plugin: NAME, ...}
//   cameras, database, targets, pretrain, eval, track, report: engine sections (docs/config.md)
// When a file changes the plugin of a section it includes, the included keys of that section
// are dropped (they belonged to the other plugin).
#pragma once

#include <calfree/params.hpp>

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <exception>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace calfree::engine {

struct Leaf {
  YAML::Node value;      // a scalar or a sequence
  std::string where;     // "FILE:LINE:COL" or "--set KEY"
  std::string base_dir;  // folder of the file that wrote it
};

// Config errors gathered instead of thrown at the first, so a config's every error is reported
// at once (`calfree check`): in file order, each line the message it would have alone.
class ConfigErrors {
 public:
  static constexpr std::size_t kMaxReported = 20;  // then "and N more"

  // Runs `f`; a ConfigError it throws is recorded. False when it threw.
  template <typename F>
  bool run(F&& f) {
    try {
      f();
      return true;
    } catch (const ConfigError& e) {
      add(std::current_exception(), e.what());
      return false;
    }
  }
  // Records the exception being handled (any kind of bad input), `message` its what().
  void add(std::exception_ptr error, std::string message);
  std::size_t size() const { return errors_.size(); }
  // One error: rethrown as it was. Several: one ConfigError, a line each, sorted by file (in the
  // order the files first appear), then line and column; messages without a line come last.
  void throw_if_any() const;

 private:
  struct Error {
    std::exception_ptr error;
    std::string message;
  };
  std::vector<Error> errors_;
};

class Config {
 public:
  // Loads a file with its includes, then applies `sets` ("a.b=value", value in YAML syntax).
  static Config load_file(const std::string& path, const std::vector<std::string>& sets = {});
  // Loads a document held in memory (the embedded default); `name` stands for the file name in
  // messages; relative paths resolve against `base_dir`.
  static Config load_string(const std::string& text, const std::string& name,
                            const std::string& base_dir, const std::vector<std::string>& sets = {});

  const std::map<std::string, Leaf>& leaves() const { return leaves_; }
  const Leaf* find(const std::string& key) const;
  // Top-level names present in the config.
  std::set<std::string> sections() const;
  // Where a section was written (for "missing required key" messages).
  std::string where(const std::string& section) const;
  const std::string& name() const { return name_; }

  // Validates `section` against `schema` and returns its parameters with defaults filled in.
  // Keys in `skip` (relative to the section) are accepted without a spec. Throws ConfigError;
  // with `errors`, records each bad key there and goes on (the Params then lack those keys).
  Params section(const std::string& section, const Schema& schema,
                 const std::set<std::string>& skip = {}, ConfigErrors* errors = nullptr) const;
  // The string value of a key, or ConfigError naming where the section is.
  std::string text(const std::string& key) const;

 private:
  void apply_set(const std::string& assignment);
  std::map<std::string, Leaf> leaves_;
  std::map<std::string, std::string> section_where_;
  std::string name_;
};

// Renders parameters as a YAML block (used by `calfree check`).
std::string to_yaml(const std::string& section, const Params& params,
                    const std::string& plugin = "");

}  // namespace calfree::engine
