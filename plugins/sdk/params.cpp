#include <calfree/params.hpp>

#include "number_text.hpp"

#include <filesystem>

namespace calfree {

namespace param {
namespace {
ParamSpec make(std::string key, ParamType type, ParamValue fallback, std::string unit,
               std::string doc) {
  ParamSpec s;
  s.key = std::move(key);
  s.type = type;
  s.fallback = std::move(fallback);
  s.unit = std::move(unit);
  s.doc = std::move(doc);
  return s;
}
}  // namespace

ParamSpec flag(std::string key, bool fallback, std::string doc) {
  return make(std::move(key), ParamType::Bool, fallback, "", std::move(doc));
}
ParamSpec integer(std::string key, std::int64_t fallback, std::string unit, std::string doc,
                  double min, double max) {
  auto s = make(std::move(key), ParamType::Int, fallback, std::move(unit), std::move(doc));
  s.min = min;
  s.max = max;
  return s;
}
ParamSpec number(std::string key, double fallback, std::string unit, std::string doc, double min,
                 double max) {
  auto s = make(std::move(key), ParamType::Number, fallback, std::move(unit), std::move(doc));
  s.min = min;
  s.max = max;
  return s;
}
ParamSpec text(std::string key, std::string fallback, std::string doc,
               std::vector<std::string> choices) {
  auto s = make(std::move(key), ParamType::String, std::move(fallback), "", std::move(doc));
  s.choices = std::move(choices);
  return s;
}
ParamSpec vec3(std::string key, Vec3 fallback, std::string unit, std::string doc) {
  return make(std::move(key), ParamType::Vec3,
              std::vector<double>{fallback.x(), fallback.y(), fallback.z()}, std::move(unit),
              std::move(doc));
}
ParamSpec numbers(std::string key, std::vector<double> fallback, std::string unit,
                  std::string doc) {
  return make(std::move(key), ParamType::NumberList, std::move(fallback), std::move(unit),
              std::move(doc));
}
ParamSpec texts(std::string key, std::vector<std::string> fallback, std::string doc) {
  return make(std::move(key), ParamType::StringList, std::move(fallback), "", std::move(doc));
}
ParamSpec required(ParamSpec spec) {
  spec.fallback.reset();
  return spec;
}
}  // namespace param

using sdk::number_text;

std::string to_yaml(const ParamValue& value) {
  struct Visitor {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return number_text(d); }
    std::string operator()(const std::string& s) const {
      if (s.empty()) return "\"\"";
      return s;
    }
    std::string operator()(const std::vector<double>& v) const {
      std::string out = "[";
      for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + number_text(v[i]);
      return out + "]";
    }
    std::string operator()(const std::vector<std::string>& v) const {
      std::string out = "[";
      for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + v[i];
      return out + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::Bool:
      return "bool";
    case ParamType::Int:
      return "integer";
    case ParamType::Number:
      return "number";
    case ParamType::String:
      return "string";
    case ParamType::Vec3:
      return "[x, y, z]";
    case ParamType::NumberList:
      return "list of numbers";
    case ParamType::StringList:
      return "list of strings";
  }
  return "?";
}

const Params::Entry& Params::entry(std::string_view key) const {
  auto it = entries_.find(key);
  if (it == entries_.end())
    throw ConfigError(section_ + "." + std::string(key) + ": no such parameter (not in schema)");
  return it->second;
}

namespace {
template <typename T>
const T& get(const Params::Entry& e, const std::string& section, std::string_view key,
             const char* type) {
  if (auto* v = std::get_if<T>(&e.value)) return *v;
  throw ConfigError(e.where + ": " + section + "." + std::string(key) + ": not a " + type);
}
}  // namespace

bool Params::flag(std::string_view key) const {
  return get<bool>(entry(key), section_, key, "bool");
}
std::int64_t Params::integer(std::string_view key) const {
  return get<std::int64_t>(entry(key), section_, key, "integer");
}
double Params::number(std::string_view key) const {
  const Entry& e = entry(key);
  if (auto* i = std::get_if<std::int64_t>(&e.value)) return static_cast<double>(*i);
  return get<double>(e, section_, key, "number");
}
const std::string& Params::text(std::string_view key) const {
  return get<std::string>(entry(key), section_, key, "string");
}
const std::vector<double>& Params::numbers(std::string_view key) const {
  return get<std::vector<double>>(entry(key), section_, key, "list of numbers");
}
const std::vector<std::string>& Params::texts(std::string_view key) const {
  return get<std::vector<std::string>>(entry(key), section_, key, "list of strings");
}
Vec3 Params::vec3(std::string_view key) const {
  const auto& v = numbers(key);
  if (v.size() != 3) fail(key, "needs exactly 3 numbers [x, y, z]");
  return Vec3(v[0], v[1], v[2]);
}
std::string Params::path(std::string_view key) const {
  const Entry& e = entry(key);
  const std::string& p = text(key);
  if (p.empty() || p == "-" || std::filesystem::path(p).is_absolute() || e.base_dir.empty())
    return p;
  return (std::filesystem::path(e.base_dir) / p).lexically_normal().string();
}
bool Params::has(std::string_view key) const { return entries_.find(key) != entries_.end(); }
std::string Params::where(std::string_view key) const {
  auto it = entries_.find(key);
  return it == entries_.end() ? std::string("default") : it->second.where;
}
void Params::fail(std::string_view key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + section_ + "." + std::string(key) + ": " + message);
}

}  // namespace calfree
