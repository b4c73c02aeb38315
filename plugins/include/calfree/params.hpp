// Plugin parameters: what a plugin declares (Schema) and what it receives (Params).
//
// Every plugin and every engine section declares its keys with a ParamSpec: type, default,
// unit, range and a one-line doc. The engine validates a config section against the schema
// (unknown key, wrong type, out of range, missing required key -> ConfigError with
// FILE:LINE:COL) and hands the plugin a Params holding every key, defaults filled in. The
// same schemas generate docs/config.md, so the reference cannot drift from the code.
//
// Keys are dotted paths inside the section: "settle.tip_mm" is `settle: {tip_mm: ...}` in YAML.
//
// A plugin reads its Params in its constructor (the factory); they are read-only values there,
// safe from any thread. Errors: ConfigError only (Params::fail for a value a plugin cannot use).
#pragma once

#include <calfree/types.hpp>

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace calfree {

enum class ParamType { Bool, Int, Number, String, Vec3, NumberList, StringList };

// A parameter value. Int is std::int64_t, Number is double, Vec3 is stored as 3 doubles.
using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<double>,
                                std::vector<std::string>>;

struct ParamSpec {
  std::string key;  // dotted path inside the section
  ParamType type = ParamType::Number;
  std::optional<ParamValue> fallback;  // the default; nullopt makes the key required
  std::string unit;                    // "mm", "px", "s", "deg", ... or empty
  std::string doc;                     // one line: what the key does
  double min = -std::numeric_limits<double>::infinity();  // numbers, ints, list elements
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  // strings: the allowed values (empty: any)
};
using Schema = std::vector<ParamSpec>;

// Builders for schema entries, so a schema reads like a table.
namespace param {
ParamSpec flag(std::string key, bool fallback, std::string doc);
ParamSpec integer(std::string key, std::int64_t fallback, std::string unit, std::string doc,
                  double min = -std::numeric_limits<double>::infinity(),
                  double max = std::numeric_limits<double>::infinity());
ParamSpec number(std::string key, double fallback, std::string unit, std::string doc,
                 double min = -std::numeric_limits<double>::infinity(),
                 double max = std::numeric_limits<double>::infinity());
ParamSpec text(std::string key, std::string fallback, std::string doc,
               std::vector<std::string> choices = {});
ParamSpec vec3(std::string key, Vec3 fallback, std::string unit, std::string doc);
ParamSpec numbers(std::string key, std::vector<double> fallback, std::string unit, std::string doc);
ParamSpec texts(std::string key, std::vector<std::string> fallback, std::string doc);
// Marks a spec as required (no default).
ParamSpec required(ParamSpec spec);
}  // namespace param

// Renders a value the way YAML would write it ("0.5", "[1, 2, 3]", "circle").
std::string to_yaml(const ParamValue& value);
const char* to_string(ParamType type);

// The validated parameters of one section. Getters throw ConfigError for a key the schema did
// not declare or a type that does not match (a programming error in the plugin).
class Params {
 public:
  struct Entry {
    ParamValue value;
    std::string where;     // "FILE:LINE:COL", "--set", or "default"
    std::string base_dir;  // folder of the file that set the value (relative paths resolve here)
  };

  Params() = default;
  explicit Params(std::string section) : section_(std::move(section)) {}

  bool flag(std::string_view key) const;
  std::int64_t integer(std::string_view key) const;
  double number(std::string_view key) const;
  const std::string& text(std::string_view key) const;
  Vec3 vec3(std::string_view key) const;
  const std::vector<double>& numbers(std::string_view key) const;
  const std::vector<std::string>& texts(std::string_view key) const;
  // A string key holding a file path, resolved against the folder of the config file that set
  // it (absolute paths and "-" unchanged).
  std::string path(std::string_view key) const;

  bool has(std::string_view key) const;
  // Where the value of `key` came from: "FILE:LINE:COL", "--set" or "default".
  std::string where(std::string_view key) const;
  // Throws ConfigError "WHERE: SECTION.KEY: message" for a value that is well-typed but unusable
  // (a camera that cannot see the tip, a URDF without the named link).
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;

  const std::string& section() const { return section_; }
  const std::map<std::string, Entry, std::less<>>& entries() const { return entries_; }
  void set(std::string key, Entry entry) { entries_[std::move(key)] = std::move(entry); }

 private:
  const Entry& entry(std::string_view key) const;
  std::string section_;
  std::map<std::string, Entry, std::less<>> entries_;
};

}  // namespace calfree
