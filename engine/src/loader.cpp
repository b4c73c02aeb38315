#include <calfree/engine/loader.hpp>

#include <spdlog/spdlog.h>

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace fs = std::filesystem;

namespace calfree::engine {
namespace {

bool valid_name(const char* name) {
  if (!name || !*name) return false;
  for (const char* c = name; *c; ++c)
    if (!(std::islower(static_cast<unsigned char>(*c)) ||
          std::isdigit(static_cast<unsigned char>(*c)) || *c == '_' || *c == '.'))
      return false;
  return true;
}

std::string handshake_diff(const AbiHandshake& got, const AbiHandshake& want) {
  std::ostringstream os;
  auto field = [&](const char* what, std::uint32_t g, std::uint32_t w) {
    if (g != w) os << (os.tellp() > 0 ? ", " : "") << what << " " << g << " (expected " << w << ")";
  };
  field("sizeof(Robot)", got.robot_size, want.robot_size);
  field("alignof(Robot)", got.robot_align, want.robot_align);
  field("sizeof(Vision)", got.vision_size, want.vision_size);
  field("alignof(Vision)", got.vision_align, want.vision_align);
  field("sizeof(Learner)", got.learner_size, want.learner_size);
  field("alignof(Learner)", got.learner_align, want.learner_align);
  field("sizeof(Params)", got.params_size, want.params_size);
  field("alignof(Params)", got.params_align, want.params_align);
  field("sizeof(Observation)", got.observation_size, want.observation_size);
  field("sizeof(MoveResult)", got.move_result_size, want.move_result_size);
  field("sizeof(EpisodeResult)", got.episode_result_size, want.episode_result_size);
  field("sizeof(std::string)", got.string_size, want.string_size);
  field("sizeof(std::vector)", got.vector_size, want.vector_size);
  field("_GLIBCXX_USE_CXX11_ABI", got.cxx11_abi, want.cxx11_abi);
  return os.str();
}

// Runs `f`, a call into the plugin named `what` in messages ("factory", "validate").
template <typename F>
auto guarded(const PluginInfo& info, const char* what, F&& f) {
  try {
    return f();
  } catch (const PluginError&) {
    throw;
  } catch (const ConfigError& e) {
    // keep the config location first; name the plugin after it
    throw ConfigError(std::string(e.what()) + " [plugin '" + info.name + "', " + info.file + "]");
  } catch (const std::exception& e) {
    throw PluginError(info.file + ": plugin '" + info.name + "': " + what + " failed: " + e.what());
  } catch (...) {
    throw PluginError(info.file + ": plugin '" + info.name + "': " + what +
                      " threw a non-exception");
  }
}

template <typename F>
auto call_factory(const PluginInfo& info, F&& make) {
  return guarded(info, "factory", [&] {
    auto* raw = make();
    if (!raw)
      throw PluginError(info.file + ": plugin '" + info.name + "': factory returned nothing");
    return raw;
  });
}

}  // namespace

std::string program_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

void PluginRegistry::load_dir(const std::string& dir, bool required) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    if (required) throw PluginError(dir + ": plugin folder does not exist");
    return;
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("calfree-") && name.ends_with(".so")) files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::string name;
    try {
      load(f, name);
    } catch (const PluginError& e) {
      // one bad file on the path must not stop every command: a config that names it fails
      if (name.empty()) {
        name = fs::path(f).stem().string().substr(std::string("calfree-").size());
      }
      skipped_.push_back({f, name, e.what()});
      spdlog::warn("skipped plugin file {}", e.what());
    }
  }
}

void PluginRegistry::load_file(const std::string& path) {
  std::string name;
  load(path, name);
}

void PluginRegistry::load(const std::string& path, std::string& name) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw PluginError(path + ": plugin file does not exist");
  const std::string file = fs::canonical(path, ec).string();
  for (const auto& p : plugins_)
    if (p.file == file) return;  // the same file reached twice: harmless
  // RTLD_LOCAL: plugins do not see each other's symbols; RTLD_NOW: missing symbols fail here
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* err = dlerror();
    throw PluginError(file + ": cannot load plugin: " + (err ? err : "not a shared library"));
  }
  // handles stay open for the life of the process: objects made by a plugin may outlive us
  dlerror();
  void* entry = dlsym(handle, CALFREE_PLUGIN_ENTRY_NAME);
  if (!entry)
    throw PluginError(file + ": not a calfree plugin: no entry point '" CALFREE_PLUGIN_ENTRY_NAME
                             "' (register it with CALFREE_REGISTER_ROBOT/VISION/LEARNER)");
  using Entry = const PluginManifest* (*)();
  const PluginManifest* m = reinterpret_cast<Entry>(entry)();
  if (!m) throw PluginError(file + ": entry point returned no manifest");
  if (m->abi_version != kAbiVersion)
    throw PluginError(file + ": ABI version " + std::to_string(m->abi_version) +
                      ", this calfree needs " + std::to_string(kAbiVersion) +
                      ": rebuild the plugin against this SDK");
  if (!(m->handshake == abi_handshake()))
    throw PluginError(file +
                      ": ABI handshake mismatch: " + handshake_diff(m->handshake, abi_handshake()) +
                      ": rebuild the plugin against this SDK with the same compiler");
  const auto kind = static_cast<std::uint32_t>(m->kind);
  if (kind < 1 || kind > 3)
    throw PluginError(file + ": unknown plugin kind " + std::to_string(kind));
  if (!valid_name(m->name))
    throw PluginError(file + ": invalid plugin name '" + std::string(m->name ? m->name : "") +
                      "' (use lower-case letters, digits, '_' and '.')");
  name = m->name;
  const bool has_factory = (m->kind == PluginKind::Robot && m->make_robot) ||
                           (m->kind == PluginKind::Vision && m->make_vision) ||
                           (m->kind == PluginKind::Learner && m->make_learner);
  if (!has_factory || !m->schema)
    throw PluginError(file + ": plugin '" + m->name + "' has no " + to_string(m->kind) +
                      " factory or no schema");
  for (const auto& p : plugins_)
    if (p.name == m->name)
      throw PluginError(file + ": plugin name '" + m->name + "' is already taken by " + p.file);
  plugins_.push_back(PluginInfo{m->kind, m->name, m->version ? m->version : "",
                                m->description ? m->description : "", file, m});
}

void PluginRegistry::load_default(const std::vector<std::string>& config_paths) {
  // the built-in plugins first: a newcomer claiming one of their names is the one blamed
  load_dir((fs::path(program_dir()) / ".." / "lib" / "calfree" / "plugins").string());
  if (const char* env = std::getenv("CALFREE_PLUGIN_PATH")) {
    std::stringstream ss(env);
    for (std::string dir; std::getline(ss, dir, ':');)
      if (!dir.empty()) load_dir(dir);
  }
  for (const auto& p : config_paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec))
      load_dir(p, true);
    else
      load_file(p);
  }
}

const PluginInfo* PluginRegistry::find(const std::string& name) const {
  for (const auto& p : plugins_)
    if (p.name == name) return &p;
  return nullptr;
}

const PluginInfo& PluginRegistry::require(PluginKind kind, const std::string& name,
                                          const std::string& where) const {
  for (const auto& s : skipped_)
    if (s.name == name)
      throw PluginError(where + ": plugin '" + name + "' cannot be used: " + s.why);
  const PluginInfo* p = find(name);
  if (p && p->kind == kind) return *p;
  if (p)
    throw ConfigError(where + ": plugin '" + name + "' is a " + to_string(p->kind) +
                      " plugin, not a " + to_string(kind) + " plugin (" + p->file + ")");
  std::string names;
  for (const auto& q : plugins_)
    if (q.kind == kind) names += (names.empty() ? "" : ", ") + q.name;
  throw ConfigError(where + ": no " + std::string(to_string(kind)) + " plugin named '" + name +
                    "' (available: " + (names.empty() ? "none found" : names) + ")");
}

std::vector<const PluginInfo*> PluginRegistry::list() const {
  std::vector<const PluginInfo*> out;
  for (const auto& p : plugins_) out.push_back(&p);
  std::sort(out.begin(), out.end(), [](const PluginInfo* a, const PluginInfo* b) {
    return std::tie(a->kind, a->name) < std::tie(b->kind, b->name);
  });
  return out;
}

void PluginRegistry::validate(const PluginInfo& info, const Params& params) const {
  if (info.manifest->validate) guarded(info, "validate", [&] { info.manifest->validate(params); });
}

std::unique_ptr<Robot> PluginRegistry::make_robot(const PluginInfo& info,
                                                  const Params& params) const {
  return std::unique_ptr<Robot>(
      call_factory(info, [&] { return info.manifest->make_robot(params); }));
}

std::unique_ptr<Vision> PluginRegistry::make_vision(const PluginInfo& info, const Params& params,
                                                    const VisionContext& context) const {
  return std::unique_ptr<Vision>(
      call_factory(info, [&] { return info.manifest->make_vision(params, context); }));
}

std::unique_ptr<Learner> PluginRegistry::make_learner(const PluginInfo& info,
                                                      const Params& params) const {
  return std::unique_ptr<Learner>(
      call_factory(info, [&] { return info.manifest->make_learner(params); }));
}

}  // namespace calfree::engine
