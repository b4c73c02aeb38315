#include <calfree/engine/loader.hpp>

#include <spdlog/spdlog.h>

#include <cxxabi.h>
#include <dlfcn.h>
#include <elf.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>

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

// dlerror()'s text with the file it starts with cut (the message names it already) and every
// mangled C++ name (_Z...) demangled, the mangled one kept in brackets for nm -D
std::string load_error(const std::string& file) {
  const char* err = dlerror();
  std::string text = err ? err : "not a shared library";
  if (text.starts_with(file + ": ")) text.erase(0, file.size() + 2);
  std::string out;
  for (std::size_t i = 0; i < text.size();) {
    const bool starts = text.compare(i, 2, "_Z") == 0 && (i == 0 || text[i - 1] == ' ');
    const std::size_t end = starts ? std::min(text.find_first_of(" ,;", i), text.size()) : i;
    int status = -1;
    char* name =
        starts ? abi::__cxa_demangle(text.substr(i, end - i).c_str(), nullptr, nullptr, &status)
               : nullptr;
    if (status == 0 && name) {
      out += std::string(name) + " [" + text.substr(i, end - i) + "]";
      i = end;
    } else {
      out += text[i++];
    }
    std::free(name);
  }
  return out;
}

// The handshake read from the file's dynamic symbol table and the loadable segment that holds
// it, running nothing in the file: the reason to give when the dynamic linker refused it. Empty
// when the file is not a 64-bit ELF of this byte order or has no such symbol.
std::optional<PluginAbi> abi_from_file(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  // n bytes at `at` into `to`, as many as the file has there
  auto read_to = [&](std::uint64_t at, void* to, std::size_t n) {
    in.clear();
    in.seekg(static_cast<std::streamoff>(at));
    in.read(static_cast<char*>(to), static_cast<std::streamsize>(n));
    return static_cast<std::size_t>(in ? n : in.gcount());
  };
  auto read = [&](std::uint64_t at, auto& out) {
    return read_to(at, &out, sizeof out) == sizeof out;
  };
  constexpr unsigned char order =
      std::endian::native == std::endian::little ? ELFDATA2LSB : ELFDATA2MSB;
  Elf64_Ehdr eh;
  if (!read(0, eh) || std::memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 ||
      eh.e_ident[EI_CLASS] != ELFCLASS64 || eh.e_ident[EI_DATA] != order)
    return std::nullopt;
  constexpr std::string_view want = CALFREE_PLUGIN_ABI_NAME;
  for (unsigned i = 0; i < eh.e_shnum; ++i) {
    Elf64_Shdr syms, names;
    if (!read(eh.e_shoff + std::uint64_t{i} * eh.e_shentsize, syms) || syms.sh_type != SHT_DYNSYM ||
        !read(eh.e_shoff + std::uint64_t{syms.sh_link} * eh.e_shentsize, names))
      continue;
    for (std::uint64_t j = 0; j < syms.sh_size / sizeof(Elf64_Sym); ++j) {
      Elf64_Sym sym;
      char name[want.size() + 1];
      if (!read(syms.sh_offset + j * sizeof(Elf64_Sym), sym) || sym.st_shndx == SHN_UNDEF ||
          !read(names.sh_offset + sym.st_name, name) ||
          std::string_view(name, sizeof name) != std::string_view(want.data(), sizeof name))
        continue;
      for (unsigned k = 0; k < eh.e_phnum; ++k) {
        Elf64_Phdr ph;
        if (!read(eh.e_phoff + std::uint64_t{k} * eh.e_phentsize, ph) || ph.p_type != PT_LOAD ||
            sym.st_value < ph.p_vaddr || sym.st_value - ph.p_vaddr >= ph.p_filesz)
          continue;
        // another ABI's handshake may be shorter or longer: what it has, zeros for the rest
        PluginAbi abi{};
        const std::uint64_t in_segment = sym.st_value - ph.p_vaddr;
        read_to(ph.p_offset + in_segment, &abi,
                std::min<std::uint64_t>({sizeof abi, sym.st_size, ph.p_filesz - in_segment}));
        return abi;
      }
    }
  }
  return std::nullopt;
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
    const std::string why = load_error(file);
    // a plugin for another SDK or standard library fails here, on a symbol of the other ABI: its
    // handshake, read from the file, says why
    if (const auto abi = abi_from_file(file))
      if (const std::string m = abi_mismatch(*abi); !m.empty()) throw PluginError(file + ": " + m);
    throw PluginError(file + ": cannot load plugin: " + why);
  }
  // handles stay open for the life of the process: objects made by a plugin may outlive us
  dlerror();
  // the handshake first, plain data: nothing of C++ is used before it matches
  const void* abi = dlsym(handle, CALFREE_PLUGIN_ABI_NAME);
  void* entry = dlsym(handle, CALFREE_PLUGIN_ENTRY_NAME);
  if (!abi && entry)
    throw PluginError(file + ": built for an older calfree (ABI 6 or before, no '" +
                      CALFREE_PLUGIN_ABI_NAME "'): rebuild the plugin against this SDK");
  if (!entry)
    throw PluginError(file + ": not a calfree plugin: no entry point" +
                      (abi ? " '" : "s '" CALFREE_PLUGIN_ABI_NAME "' and '") +
                      CALFREE_PLUGIN_ENTRY_NAME
                      "' (register it with CALFREE_REGISTER_ROBOT/VISION/LEARNER)");
  if (const std::string m = abi_mismatch(*static_cast<const PluginAbi*>(abi)); !m.empty())
    throw PluginError(file + ": " + m);
  using Entry = const PluginManifest* (*)();
  const PluginManifest* m = reinterpret_cast<Entry>(entry)();
  if (!m) throw PluginError(file + ": entry point returned no manifest");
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
