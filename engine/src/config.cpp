#include <calfree/engine/config.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <tuple>

namespace fs = std::filesystem;

namespace calfree::engine {
namespace {

std::string mark(const std::string& file, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.is_null()) return file;
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

std::string describe(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

struct Parsed {
  std::map<std::string, Leaf> leaves;
  std::map<std::string, std::string> sections;
};

void erase_prefix(std::map<std::string, Leaf>& leaves, const std::string& key) {
  leaves.erase(key);
  const std::string prefix = key + ".";
  for (auto it = leaves.lower_bound(prefix); it != leaves.end() && it->first.starts_with(prefix);)
    it = leaves.erase(it);
}

// Sets `key`, replacing whatever stood at it, under it, or above it.
void put(std::map<std::string, Leaf>& leaves, const std::string& key, Leaf leaf) {
  erase_prefix(leaves, key);
  for (auto dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1))
    leaves.erase(key.substr(0, dot));
  leaves[key] = std::move(leaf);
}

// YAML aliases share nodes: a few lines can name a map of 2^30 entries (each level an alias of the
// one before, twice), and an alias inside its own anchor names a map nested without end. Every
// walk over such a tree (flattening, printing, validating) would never end or would overflow the
// stack, so each document is measured once, right after parsing. No real config comes near.
constexpr std::size_t kMaxEntries = 10000;
constexpr int kMaxDepth = 32;

void check_size(const YAML::Node& node, const std::string& file, int depth, std::size_t& entries) {
  if (!node.IsMap() && !node.IsSequence()) return;
  if (depth > kMaxDepth)
    throw ConfigError(mark(file, node) + ": nested deeper than " + std::to_string(kMaxDepth) +
                      " levels (an alias inside its own anchor?)");
  for (const auto& item : node) {
    const YAML::Node& value = node.IsMap() ? item.second : static_cast<const YAML::Node&>(item);
    if (++entries > kMaxEntries)
      throw ConfigError(mark(file, node.IsMap() ? item.first : value) + ": more than " +
                        std::to_string(kMaxEntries) +
                        " entries in one document (an alias that repeats a map inside itself?)");
    check_size(value, file, depth + 1, entries);
  }
}

// Throws ConfigError when the document `node` (named `where` in errors) is too deep or too big.
void check_size(const YAML::Node& node, const std::string& where) {
  std::size_t entries = 0;
  check_size(node, where, 0, entries);
}

// Parses one YAML document; `where` names it in errors (a file, or "--set KEY").
YAML::Node load_yaml(const std::string& text, const std::string& where) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": YAML error: " + e.msg);
  }
  check_size(root, where);
  return root;
}

void flatten(const YAML::Node& node, const std::string& prefix, const std::string& file,
             const std::string& base_dir, Parsed& out) {
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      throw ConfigError(mark(file, kv.first) + ": keys must be plain names");
    const std::string name = kv.first.Scalar();
    if (name.empty() || name.find('.') != std::string::npos)
      throw ConfigError(mark(file, kv.first) + ": '" + name +
                        "' is not a valid key (no dots, not empty)");
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (prefix.empty()) out.sections[key] = mark(file, kv.first);
    if (kv.second.IsMap()) {
      flatten(kv.second, key, file, base_dir, out);
    } else {
      put(out.leaves, key, Leaf{kv.second, mark(file, kv.second), base_dir});
    }
  }
}

Parsed parse(const YAML::Node& root, const std::string& file, const std::string& base_dir,
             std::vector<std::string>& stack);

Parsed parse_file(const std::string& path, const std::string& where,
                  std::vector<std::string>& stack) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  if (std::find(stack.begin(), stack.end(), canonical.string()) != stack.end())
    throw ConfigError(where + ": include cycle: " + path + " includes itself");
  std::ifstream in(path);
  if (!in) throw ConfigError((where.empty() ? path : where + ": " + path) + ": cannot open config");
  std::stringstream text;
  text << in.rdbuf();
  const YAML::Node root = load_yaml(text.str(), path);
  stack.push_back(canonical.string());
  Parsed p = parse(root, path, fs::path(path).parent_path().string(), stack);
  stack.pop_back();
  return p;
}

Parsed parse(const YAML::Node& root, const std::string& file, const std::string& base_dir,
             std::vector<std::string>& stack) {
  Parsed out;
  if (!root || root.IsNull()) return out;
  if (!root.IsMap()) throw ConfigError(mark(file, root) + ": a config must be a map of sections");
  // includes first, so this file's keys override them
  if (const YAML::Node inc = root["include"]) {
    std::vector<YAML::Node> names;
    if (inc.IsScalar())
      names.push_back(inc);
    else if (inc.IsSequence())
      for (const auto& n : inc) names.push_back(n);
    else
      throw ConfigError(mark(file, inc) + ": include: expected a file name or a list of them");
    for (const auto& n : names) {
      if (!n.IsScalar())
        throw ConfigError(mark(file, n) + ": include: expected a file name, got " + describe(n));
      fs::path p = n.Scalar();
      if (p.is_relative()) p = fs::path(base_dir) / p;
      Parsed sub = parse_file(p.lexically_normal().string(), mark(file, n), stack);
      for (auto& [k, v] : sub.leaves) put(out.leaves, k, std::move(v));
      for (auto& [k, v] : sub.sections) out.sections.emplace(k, v);
    }
  }
  Parsed mine;
  for (const auto& kv : root) {
    if (kv.first.IsScalar() && kv.first.Scalar() == "include") continue;
    Parsed one;
    const std::string name = kv.first.IsScalar() ? kv.first.Scalar() : "";
    if (!kv.first.IsScalar())
      throw ConfigError(mark(file, kv.first) + ": keys must be plain names");
    if (kv.second.IsMap()) {
      flatten(kv.second, name, file, base_dir, one);
    } else {
      put(one.leaves, name, Leaf{kv.second, mark(file, kv.second), base_dir});
    }
    mine.sections[name] = mark(file, kv.first);
    // a section whose plugin changes drops the included keys of the old plugin
    auto plugin = one.leaves.find(name + ".plugin");
    auto old = out.leaves.find(name + ".plugin");
    if (plugin != one.leaves.end() && old != out.leaves.end() && plugin->second.value.IsScalar() &&
        old->second.value.IsScalar() && plugin->second.value.Scalar() != old->second.value.Scalar())
      erase_prefix(out.leaves, name);
    for (auto& [k, v] : one.leaves) put(out.leaves, k, std::move(v));
  }
  for (auto& [k, v] : mine.sections) out.sections[k] = v;
  return out;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

bool is_number(const YAML::Node& n, double& out) {
  if (!n.IsScalar()) return false;
  try {
    out = n.as<double>();
  } catch (const YAML::Exception&) {
    return false;
  }
  return std::isfinite(out) || n.Scalar().find("inf") != std::string::npos;
}

// Converts a YAML value to the type of its spec, or explains why not.
ParamValue convert(const ParamSpec& spec, const YAML::Node& n, const std::string& where,
                   const std::string& full_key) {
  auto fail = [&](const std::string& what) -> ParamValue {
    throw ConfigError(where + ": " + full_key + ": " + what);
  };
  auto check_range = [&](double v) {
    // numbers as they were written: the shortest text that reads back as the number
    if (v < spec.min || v > spec.max)
      fail(fmt::format("value {} out of range [{}, {}]{}", v, spec.min, spec.max,
                       spec.unit.empty() ? "" : " " + spec.unit));
  };
  double d = 0;
  switch (spec.type) {
    case ParamType::Bool: {
      bool b = false;
      if (!n.IsScalar() || !YAML::convert<bool>::decode(n, b))
        fail("expected true or false, got " + describe(n));
      return b;
    }
    case ParamType::Int: {
      if (!is_number(n, d) || std::floor(d) != d || std::fabs(d) > 9.0e15)
        fail("expected an integer, got " + describe(n));
      check_range(d);
      return static_cast<std::int64_t>(d);
    }
    case ParamType::Number:
      if (!is_number(n, d)) fail("expected a number, got " + describe(n));
      check_range(d);
      return d;
    case ParamType::String: {
      if (!n.IsScalar()) fail("expected a string, got " + describe(n));
      const std::string s = n.Scalar();
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), s) == spec.choices.end()) {
        std::string all;
        for (const auto& c : spec.choices) all += (all.empty() ? "" : ", ") + c;
        fail("'" + s + "' is not one of: " + all);
      }
      return s;
    }
    case ParamType::Vec3:
    case ParamType::NumberList: {
      if (!n.IsSequence())
        fail(std::string("expected ") + to_string(spec.type) + ", got " + describe(n));
      if (spec.type == ParamType::Vec3 && n.size() != 3)
        fail("expected [x, y, z] (3 numbers), got " + std::to_string(n.size()));
      std::vector<double> v;
      for (const auto& e : n) {
        if (!is_number(e, d)) fail("expected a number in the list, got " + describe(e));
        check_range(d);
        v.push_back(d);
      }
      return v;
    }
    case ParamType::StringList: {
      std::vector<std::string> v;
      if (n.IsScalar()) {
        v.push_back(n.Scalar());
        return v;
      }
      if (!n.IsSequence()) fail("expected a list of strings, got " + describe(n));
      for (const auto& e : n) {
        if (!e.IsScalar()) fail("expected a string in the list, got " + describe(e));
        v.push_back(e.Scalar());
      }
      return v;
    }
  }
  return fail("unsupported type");
}

}  // namespace

void ConfigErrors::add(std::exception_ptr error, std::string message) {
  errors_.push_back({std::move(error), std::move(message)});
}

void ConfigErrors::throw_if_any() const {
  if (errors_.empty()) return;
  if (errors_.size() == 1) std::rethrow_exception(errors_.front().error);
  // FILE:LINE:COL: ... (a file name may hold colons: the first ":LINE:COL: " ends it)
  static const std::regex located(R"(^(.*?):(\d+):(\d+): )");
  struct Line {
    std::size_t file;  // rank of the file by first appearance; unlocated messages last
    long line, col;
    std::size_t index;
  };
  std::vector<std::string> files;
  std::vector<Line> lines;
  for (std::size_t i = 0; i < errors_.size(); ++i) {
    std::smatch m;
    const std::string& text = errors_[i].message;
    if (!std::regex_search(text, m, located)) {
      lines.push_back({std::size_t(-1), 0, 0, i});
      continue;
    }
    auto f = std::find(files.begin(), files.end(), m[1].str());
    if (f == files.end()) f = files.insert(files.end(), m[1].str());
    lines.push_back({static_cast<std::size_t>(f - files.begin()), std::stol(m[2].str()),
                     std::stol(m[3].str()), i});
  }
  std::stable_sort(lines.begin(), lines.end(), [](const Line& a, const Line& b) {
    return std::tie(a.file, a.line, a.col) < std::tie(b.file, b.line, b.col);
  });
  std::string text;
  for (std::size_t k = 0; k < lines.size() && k < kMaxReported; ++k)
    text += (k ? "\n" : "") + errors_[lines[k].index].message;
  if (lines.size() > kMaxReported)
    text += fmt::format("\nand {} more", lines.size() - kMaxReported);
  throw ConfigError(text);
}

Config Config::load_file(const std::string& path, const std::vector<std::string>& sets) {
  std::vector<std::string> stack;
  Parsed p = parse_file(path, "", stack);
  Config c;
  c.leaves_ = std::move(p.leaves);
  c.section_where_ = std::move(p.sections);
  c.name_ = path;
  for (const auto& s : sets) c.apply_set(s);
  return c;
}

Config Config::load_string(const std::string& text, const std::string& name,
                           const std::string& base_dir, const std::vector<std::string>& sets) {
  const YAML::Node root = load_yaml(text, name);
  std::vector<std::string> stack;
  Parsed p = parse(root, name, base_dir, stack);
  Config c;
  c.leaves_ = std::move(p.leaves);
  c.section_where_ = std::move(p.sections);
  c.name_ = name;
  for (const auto& s : sets) c.apply_set(s);
  return c;
}

void Config::apply_set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set " + assignment + ": expected KEY=VALUE, e.g. robot.dynamics=full");
  const std::string key = assignment.substr(0, eq);
  const std::string where = "--set " + key;
  if (key.front() == '.' || key.back() == '.' || key.find("..") != std::string::npos)
    throw ConfigError(where + ": '" + key + "' is not a valid dotted key");
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::ParserException& e) {
    throw ConfigError(where + ": value is not valid YAML: " + e.msg);
  }
  check_size(value, where);
  if (value.IsMap()) throw ConfigError(where + ": value must be a scalar or a list");
  if (!value.IsDefined() || value.IsNull()) value = YAML::Node(std::string());
  const std::string section = key.substr(0, key.find('.'));
  if (key == section + ".plugin") {
    auto old = leaves_.find(key);
    if (old != leaves_.end() && old->second.value.IsScalar() &&
        old->second.value.Scalar() != value.Scalar()) {
      // the section's keys belong to the old plugin: they go, and the user hears which
      std::string dropped;
      const std::string prefix = section + ".";
      for (auto it = leaves_.lower_bound(prefix);
           it != leaves_.end() && it->first.starts_with(prefix); ++it)
        // (the embedded default's keys go silently: switching its plugin is the common case)
        if (it->first != key && !it->second.where.starts_with("<embedded"))
          dropped += (dropped.empty() ? "" : ", ") + it->first;
      if (!dropped.empty())
        spdlog::warn(
            "{}={}: the keys set for plugin '{}' are dropped ({}); set the ones plugin "
            "'{}' has again with --set",
            where, value.Scalar(), old->second.value.Scalar(), dropped, value.Scalar());
      erase_prefix(leaves_, section);
    }
  }
  put(leaves_, key, Leaf{value, where, fs::current_path().string()});
  section_where_.emplace(section, where);
}

const Leaf* Config::find(const std::string& key) const {
  auto it = leaves_.find(key);
  return it == leaves_.end() ? nullptr : &it->second;
}

std::set<std::string> Config::sections() const {
  std::set<std::string> out;
  for (const auto& [k, v] : leaves_) out.insert(k.substr(0, k.find('.')));
  for (const auto& [k, v] : section_where_) out.insert(k);
  return out;
}

std::string Config::where(const std::string& section) const {
  auto it = section_where_.find(section);
  return it == section_where_.end() ? name_ : it->second;
}

std::string Config::text(const std::string& key) const {
  const Leaf* l = find(key);
  if (!l)
    throw ConfigError(where(key.substr(0, key.find('.'))) + ": missing required key '" + key + "'");
  if (!l->value.IsScalar())
    throw ConfigError(l->where + ": " + key + ": expected a name, got " + describe(l->value));
  return l->value.Scalar();
}

Params Config::section(const std::string& section, const Schema& schema,
                       const std::set<std::string>& skip, ConfigErrors* errors) const {
  Params out(section);
  const std::string prefix = section + ".";
  std::map<std::string, const ParamSpec*> specs;
  for (const auto& s : schema) specs[s.key] = &s;
  // each key on its own: with `errors`, one bad key does not hide the next
  auto each = [errors](auto&& check) {
    if (errors)
      errors->run(check);
    else
      check();
  };
  for (auto it = leaves_.lower_bound(prefix); it != leaves_.end() && it->first.starts_with(prefix);
       ++it) {
    const std::string rel = it->first.substr(prefix.size());
    if (skip.count(rel)) continue;
    each([&] {
      auto spec = specs.find(rel);
      if (spec == specs.end()) {
        // a map where a value was expected, or a name nobody declared
        std::string hint;
        std::size_t best = 4;
        for (const auto& s : schema) {
          if (s.key.starts_with(rel + "."))
            throw ConfigError(it->second.where + ": " + section + "." + rel +
                              ": expected a map with key '" + s.key.substr(rel.size() + 1) +
                              "', got " + describe(it->second.value));
          const std::size_t d = edit_distance(rel, s.key);
          if (d < best) {
            best = d;
            hint = " (did you mean '" + s.key + "'?)";
          }
        }
        if (hint.empty() && !schema.empty()) {
          hint = " (known keys:";
          for (const auto& s : schema) hint += " " + s.key;
          hint += ")";
        }
        throw ConfigError(it->second.where + ": " + section + ": unknown key '" + rel + "'" + hint);
      }
      out.set(rel, Params::Entry{convert(*spec->second, it->second.value, it->second.where,
                                         section + "." + rel),
                                 it->second.where, it->second.base_dir});
    });
  }
  // a key written but refused above is not filled in with its default
  std::set<std::string> written;
  for (auto it = leaves_.lower_bound(prefix); it != leaves_.end() && it->first.starts_with(prefix);
       ++it)
    written.insert(it->first.substr(prefix.size()));
  for (const auto& s : schema) {
    if (out.has(s.key) || written.count(s.key)) continue;
    // a leaf above the key ("workspace: 5" for workspace.min_mm): the loop above reported it
    bool under_leaf = false;
    for (auto dot = s.key.find('.'); dot != std::string::npos; dot = s.key.find('.', dot + 1))
      under_leaf = under_leaf || written.count(s.key.substr(0, dot));
    if (under_leaf) continue;
    each([&] {
      if (!s.fallback)
        throw ConfigError(where(section) + ": " + section + ": missing required key '" + s.key +
                          "'" + (s.doc.empty() ? "" : " (" + s.doc + ")"));
      out.set(s.key, Params::Entry{*s.fallback, "default", ""});
    });
  }
  return out;
}

std::string to_yaml(const std::string& section, const Params& params, const std::string& plugin) {
  // nested maps from dotted keys, in key order
  std::ostringstream os;
  os << section << ":\n";
  if (!plugin.empty()) os << "  plugin: " << plugin << "\n";
  std::vector<std::string> open;
  for (const auto& [key, entry] : params.entries()) {
    std::vector<std::string> parts;
    std::stringstream ss(key);
    for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
    std::size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common])
      ++common;
    open.resize(common);
    for (std::size_t i = common; i + 1 < parts.size(); ++i) {
      os << std::string(2 * (i + 1), ' ') << parts[i] << ":\n";
      open.push_back(parts[i]);
    }
    os << std::string(2 * parts.size(), ' ') << parts.back() << ": "
       << calfree::to_yaml(entry.value) << "\n";
  }
  return os.str();
}

}  // namespace calfree::engine
