// Plugin parameters: what a plugin declares (Schema) and what it receives (Params), and the typed
// parameter structs (Field, Fields, schema_of, load) that give both from one definition per key.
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

#include <concepts>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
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

// ---------------------------------------------------------------------------------------------
// Typed parameters: one definition per key.
//
// A section's parameters are a struct whose member initializers are the defaults, and whose
// static fields() names each key once: key, member, unit, doc, range (the pattern of Drake's
// name-value pairs). From that one list come the schema (validation, `calfree reference`,
// `calfree plugins --json`) and the loading, so a key cannot be documented, defaulted or read
// in two ways:
//
//   struct GantryParameters {
//     double speed_mm_s = 200;                  // the default is the member's initializer
//     std::string port;                         // required below: no default
//     Vec3 home_mm{0, 0, 300};
//     enum class Homing { Switch, Index } homing = Homing::Switch;
//     static calfree::Fields<GantryParameters> fields() {
//       using P = GantryParameters;
//       using namespace calfree::param;
//       return {
//           field("speed_mm_s", &P::speed_mm_s, "mm/s", "top speed of each axis", 1, 5000),
//           required(field("port", &P::port, "", "serial device of the controller")),
//           field("home_mm", &P::home_mm, "mm", "where home() goes, base frame"),
//           one_of("homing", &P::homing, {{"switch", P::Homing::Switch},
//                                         {"index", P::Homing::Index}}, "how axes find zero"),
//       };
//     }
//   };
//   class Gantry : public calfree::Robot {
//    public:
//     using Parameters = GantryParameters;  // CALFREE_REGISTER_* derives schema() from it
//     explicit Gantry(const calfree::Params& p) : cfg_(calfree::load<Parameters>(p)) {}
//     ...
//
// Member types and the key's type: bool -> bool; any other integral -> integer (the range is
// also kept inside the member type's); double -> number; std::string -> string (one_of: a set
// of values; file: a path resolved against the config file's folder); an enum -> string, one of
// its named values (one_of); Vec3 -> [x, y, z]; std::vector<double> -> list of numbers;
// std::vector<std::string> -> list of strings. A nested struct's fields come in under a key
// prefix with group("settle.", &P::settle, SettleParameters::fields()); its defaults are the
// outer struct's member, so two groups of one struct can have different defaults.

template <typename T>
struct Field {
  ParamSpec spec;         // key, type, unit, doc, range; schema_of() fills the default from T{}
  bool required = false;  // no default: the config must set it
  std::function<ParamValue(const T&)> get;                        // the member, as a value
  std::function<void(T&, const Params&, std::string_view)> read;  // the member, from params
};
template <typename T>
using Fields = std::vector<Field<T>>;

namespace param {
namespace detail {
inline constexpr double kInf = std::numeric_limits<double>::infinity();

template <typename M>
constexpr ParamType type_of() {
  if constexpr (std::is_same_v<M, bool>)
    return ParamType::Bool;
  else if constexpr (std::is_integral_v<M>)
    return ParamType::Int;
  else if constexpr (std::is_floating_point_v<M>)
    return ParamType::Number;
  else if constexpr (std::is_same_v<M, std::string>)
    return ParamType::String;
  else if constexpr (std::is_same_v<M, Vec3>)
    return ParamType::Vec3;
  else if constexpr (std::is_same_v<M, std::vector<double>>)
    return ParamType::NumberList;
  else if constexpr (std::is_same_v<M, std::vector<std::string>>)
    return ParamType::StringList;
  else
    static_assert(sizeof(M) == 0, "calfree::param::field: no parameter type for this member");
}

template <typename M>
ParamValue to_value(const M& m) {
  if constexpr (std::is_same_v<M, bool>)
    return m;
  else if constexpr (std::is_integral_v<M>)
    return static_cast<std::int64_t>(m);
  else if constexpr (std::is_floating_point_v<M>)
    return static_cast<double>(m);
  else if constexpr (std::is_same_v<M, Vec3>)
    return std::vector<double>{m.x(), m.y(), m.z()};
  else
    return m;
}

template <typename M>
M from(const Params& p, std::string_view key) {
  if constexpr (std::is_same_v<M, bool>)
    return p.flag(key);
  else if constexpr (std::is_integral_v<M>)
    return static_cast<M>(p.integer(key));
  else if constexpr (std::is_floating_point_v<M>)
    return static_cast<M>(p.number(key));
  else if constexpr (std::is_same_v<M, std::string>)
    return p.text(key);
  else if constexpr (std::is_same_v<M, Vec3>)
    return p.vec3(key);
  else if constexpr (std::is_same_v<M, std::vector<double>>)
    return p.numbers(key);
  else
    return p.texts(key);
}
}  // namespace detail

// The key held by `member`; its type follows the member's (above). min and max bound numbers,
// integers and list elements.
template <typename T, typename M>
Field<T> field(std::string key, M T::*member, std::string unit, std::string doc,
               double min = -detail::kInf, double max = detail::kInf) {
  Field<T> f;
  f.spec.key = std::move(key);
  f.spec.type = detail::type_of<M>();
  f.spec.unit = std::move(unit);
  f.spec.doc = std::move(doc);
  if constexpr (std::is_integral_v<M> && !std::is_same_v<M, bool>) {
    // an integer key never holds what its member cannot
    min = std::max(min, static_cast<double>(std::numeric_limits<M>::lowest()));
    max = std::min(max, static_cast<double>(std::numeric_limits<M>::max()));
  }
  f.spec.min = min;
  f.spec.max = max;
  f.get = [member](const T& t) { return detail::to_value(t.*member); };
  f.read = [member](T& t, const Params& p, std::string_view k) {
    t.*member = detail::from<M>(p, k);
  };
  return f;
}

// A string key that takes one of `choices`.
template <typename T>
Field<T> one_of(std::string key, std::string T::*member, std::vector<std::string> choices,
                std::string doc) {
  Field<T> f = field(std::move(key), member, "", std::move(doc));
  f.spec.choices = std::move(choices);
  return f;
}

// An enum member, written in the config as one of its names.
template <typename T, typename E>
requires std::is_enum_v<E> Field<T> one_of(std::string key, E T::*member,
                                           std::vector<std::pair<std::string, E>> names,
                                           std::string doc) {
  Field<T> f;
  f.spec.key = std::move(key);
  f.spec.type = ParamType::String;
  f.spec.doc = std::move(doc);
  for (const auto& n : names) f.spec.choices.push_back(n.first);
  f.get = [member, names](const T& t) -> ParamValue {
    for (const auto& n : names)
      if (n.second == t.*member) return n.first;
    return std::string();  // a default outside the names: schema_of() gives "" (a bug to see)
  };
  f.read = [member, names](T& t, const Params& p, std::string_view k) {
    const std::string& v = p.text(k);
    for (const auto& n : names)
      if (n.first == v) t.*member = n.second;
  };
  return f;
}

// A string key holding a file path, read resolved against the folder of the config file that
// set it (Params::path).
template <typename T>
Field<T> file(std::string key, std::string T::*member, std::string doc) {
  Field<T> f = field(std::move(key), member, "", std::move(doc));
  f.read = [member](T& t, const Params& p, std::string_view k) { t.*member = p.path(k); };
  return f;
}

// Marks a field as required: the config must set it; the member's initializer is unused.
template <typename T>
Field<T> required(Field<T> f) {
  f.required = true;
  return f;
}

// The fields of the struct in `member`, under `prefix` ("settle." gives settle.tip_mm).
template <typename T, typename S>
Fields<T> group(const std::string& prefix, S T::*member, const Fields<S>& fields) {
  Fields<T> out;
  for (const Field<S>& g : fields) {
    Field<T> f;
    f.spec = g.spec;
    f.spec.key = prefix + g.spec.key;
    f.required = g.required;
    f.get = [member, get = g.get](const T& t) { return get(t.*member); };
    f.read = [member, read = g.read](T& t, const Params& p, std::string_view k) {
      read(t.*member, p, k);
    };
    out.push_back(std::move(f));
  }
  return out;
}

// Fields and groups in order, as one list: list<P>(field(...), group(...), field(...)).
template <typename T, typename... Parts>
Fields<T> list(Parts&&... parts) {
  Fields<T> out;
  auto add = [&out](auto&& part) {
    if constexpr (std::is_same_v<std::decay_t<decltype(part)>, Field<T>>)
      out.push_back(std::forward<decltype(part)>(part));
    else
      for (auto& f : part) out.push_back(f);
  };
  (add(std::forward<Parts>(parts)), ...);
  return out;
}
}  // namespace param

// The schema of a typed parameter struct: its fields, the defaults those of `defaults`.
template <typename T>
Schema schema_of(const Fields<T>& fields, const T& defaults = T{}) {
  Schema s;
  s.reserve(fields.size());
  for (const Field<T>& f : fields) {
    ParamSpec spec = f.spec;
    if (!f.required) spec.fallback = f.get(defaults);
    s.push_back(std::move(spec));
  }
  return s;
}
template <typename T>
requires requires { T::fields(); }
Schema schema_of() { return schema_of<T>(T::fields()); }

// The struct from a section's validated params (every key present: the engine filled defaults).
template <typename T>
T load(const Params& params, const Fields<T>& fields) {
  T t{};
  for (const Field<T>& f : fields) f.read(t, params, f.spec.key);
  return t;
}
template <typename T>
requires requires { T::fields(); }
T load(const Params& params) { return load<T>(params, T::fields()); }

}  // namespace calfree
