// The plugin ABI: a plugin is a shared library exporting two C symbols. `calfree_plugin_abi` is a
// PluginAbi, plain data: the loader checks it (ABI version, SDK version, standard library,
// sizeof/alignof table) before it uses any C++ symbol of the plugin, and reads it from the file
// itself when the dynamic linker refuses the file (a plugin built against another libstdc++ ABI
// fails there, on a symbol of that ABI). `calfree_plugin_manifest` returns the PluginManifest:
// kind, name, version, schema and factory.
//
// A plugin author writes a class and registers it with one macro, which writes both:
//
//   class PointRobot : public calfree::Robot {
//    public:
//     using Parameters = PointParameters;              // its config keys (params.hpp)
//     static void validate(const calfree::Params& p);  // optional: checks across keys
//     explicit PointRobot(const calfree::Params& p)    // gets its own validated section
//         : cfg_(calfree::load<Parameters>(p)) {}
//     ...
//   };
//   CALFREE_REGISTER_ROBOT(PointRobot, "point", "1.0.0", "A point whose tip follows commands")
//
// Vision classes take (const Params&, const VisionContext&) and hand the context's rig to their
// base, Vision(context.rig); learner classes take (const Params&). Each kind implements its
// interface's protected do_* methods; the public ones check arguments and results (the contract
// in robot.hpp, vision.hpp, learner.hpp). The factory may throw (ConfigError for a bad value,
// anything else for a failure); the loader reports it with the plugin's file and exits with
// status 2.
//
// `validate`, when the class declares it, checks what the schema cannot: a key against another
// ("must be below step_mm"), a file a key names. It must build, open and move nothing:
// `calfree check` runs it on every plugin section without making a plugin, and the factory runs
// it before the constructor, so a constructor sees only parameters it accepted. Report with
// `params.fail(key, why)`.
#pragma once

#include <calfree/learner.hpp>
#include <calfree/params.hpp>
#include <calfree/robot.hpp>
#include <calfree/version.hpp>
#include <calfree/vision.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

// (CALFREE_ALLOW_ABI_MISMATCH: only for the loader's tests, which build such a plugin on purpose)
#if defined(_GLIBCXX_USE_CXX11_ABI) && CALFREE_SDK_CXX11_ABI >= 0 && \
    _GLIBCXX_USE_CXX11_ABI != CALFREE_SDK_CXX11_ABI && !defined(CALFREE_ALLOW_ABI_MISMATCH)
#error \
    "calfree plugin: compiled with another libstdc++ string ABI (_GLIBCXX_USE_CXX11_ABI) than the calfree SDK was built with: remove -D_GLIBCXX_USE_CXX11_ABI from the plugin's flags"
#endif

namespace calfree {

// Bumped whenever an SDK type changes layout or a virtual method is added or reordered.
// 5: Environment takes a GroundTruth; 6: MarkerSighting::why (a std::string) says why a marker is
// not seen, so messages can name the camera, the marker and the reason; 7: the handshake is the C
// symbol calfree_plugin_abi (PluginAbi), out of the manifest, so it is checked before any C++
// symbol is needed; PluginManifest::validate; Robot's state, advance, home and stop are public
// non-virtual methods over protected do_* virtuals (advance checks its argument); 8: Vision's
// observe and Learner's run likewise over do_observe / do_run, Vision takes the rig (its image
// sizes) in its constructor, and the SDK checks every plugin's results (PluginFault, types.hpp);
// 9: Learner's capabilities (database_reacher, streaming_optimiser: new virtual methods)
inline constexpr std::uint32_t kAbiVersion = 9;
// PluginAbi::magic: the symbol is calfree's handshake ("CFAB")
inline constexpr std::uint32_t kAbiMagic = 0x42414643;

// The handshake, as the plugin was compiled: fixed-width integers and characters only, no
// pointer, so it means the same to any compiler and standard library, and it can be read from the
// file without running anything in it. magic, abi_version and size open it in every ABI version,
// so any calfree can tell which one a plugin has. A mismatch in the table means the plugin was
// built against another SDK or with another standard library, and calling into it would corrupt
// memory.
struct PluginAbi {
  std::uint32_t magic;        // kAbiMagic
  std::uint32_t abi_version;  // kAbiVersion
  std::uint32_t size;         // sizeof(PluginAbi)
  std::uint32_t stdlib;       // 1 libstdc++, 2 libc++, 0 another
  std::uint32_t cxx11_abi;    // _GLIBCXX_USE_CXX11_ABI (std::string and std::list of libstdc++)
  std::uint32_t string_size, vector_size;
  std::uint32_t robot_size, robot_align;
  std::uint32_t vision_size, vision_align;
  std::uint32_t learner_size, learner_align;
  std::uint32_t params_size, params_align;
  std::uint32_t observation_size, move_result_size, episode_result_size;
  char sdk_version[16];  // CALFREE_SDK_VERSION; major.minor must match
  char compiler[64];     // __VERSION__, named in a mismatch's message only
};

constexpr PluginAbi plugin_abi() {
  PluginAbi a{};
  a.magic = kAbiMagic;
  a.abi_version = kAbiVersion;
  a.size = sizeof(PluginAbi);
#if defined(__GLIBCXX__)
  a.stdlib = 1;
#elif defined(_LIBCPP_VERSION)
  a.stdlib = 2;
#endif
#ifdef _GLIBCXX_USE_CXX11_ABI
  a.cxx11_abi = static_cast<std::uint32_t>(_GLIBCXX_USE_CXX11_ABI);
#endif
  a.string_size = sizeof(std::string);
  a.vector_size = sizeof(std::vector<int>);
  a.robot_size = sizeof(Robot);
  a.robot_align = alignof(Robot);
  a.vision_size = sizeof(Vision);
  a.vision_align = alignof(Vision);
  a.learner_size = sizeof(Learner);
  a.learner_align = alignof(Learner);
  a.params_size = sizeof(Params);
  a.params_align = alignof(Params);
  a.observation_size = sizeof(Observation);
  a.move_result_size = sizeof(MoveResult);
  a.episode_result_size = sizeof(EpisodeResult);
  auto copy = [](char* to, std::size_t n, const char* from) {
    for (std::size_t i = 0; i + 1 < n && from[i]; ++i) to[i] = from[i];
  };
  copy(a.sdk_version, sizeof a.sdk_version, CALFREE_SDK_VERSION);
  copy(a.compiler, sizeof a.compiler, __VERSION__);
  return a;
}

// Why a plugin with handshake `plugin` cannot be loaded into this program, or "" when it can: one
// phrase for a message that starts with the file, e.g. "ABI version 7, this calfree needs 8:
// rebuild the plugin against this SDK".
std::string abi_mismatch(const PluginAbi& plugin);

struct PluginManifest {
  PluginKind kind;
  const char* name;         // unique among plugins of all kinds: [a-z0-9_.]+
  const char* version;      // the plugin's own version, e.g. "1.0.0"
  const char* description;  // one line
  Schema (*schema)();       // the keys of the plugin's config section (besides `plugin`)
  // Exactly one factory is set, the one of `kind`. Ownership passes to the caller.
  Robot* (*make_robot)(const Params&);
  Vision* (*make_vision)(const Params&, const VisionContext&);
  Learner* (*make_learner)(const Params&);
  // The class's `static void validate(const Params&)`, or nullptr when it has none.
  void (*validate)(const Params&);
};

namespace detail {
using ValidateFn = void (*)(const Params&);
template <typename Class>
constexpr ValidateFn validator() {
  if constexpr (requires(const Params& p) { Class::validate(p); })
    return [](const Params& p) { Class::validate(p); };
  else
    return nullptr;
}
// The class's schema: schema_of<Class::Parameters>() (its typed parameter struct, params.hpp), or
// its own static Schema schema() for a class without one.
using SchemaFn = Schema (*)();
template <typename Class>
constexpr SchemaFn schema_fn() {
  constexpr bool typed = requires { typename Class::Parameters; };
  constexpr bool own = requires { Class::schema(); };
  static_assert(typed != own,
                "a calfree plugin class declares its keys once: either `using Parameters = ...;` "
                "(a typed parameter struct with fields()) or `static calfree::Schema schema();`");
  if constexpr (typed)
    return [] { return schema_of<typename Class::Parameters>(); };
  else
    return &Class::schema;
}
// Runs the class's validate, if any, before the constructor.
template <typename Class>
void validate(const Params& p) {
  if constexpr (requires { Class::validate(p); }) Class::validate(p);
}
}  // namespace detail

}  // namespace calfree

#define CALFREE_PLUGIN_ENTRY_NAME "calfree_plugin_manifest"
#define CALFREE_PLUGIN_ABI_NAME "calfree_plugin_abi"

// constinit: the handshake is data in the file, computed by the compiler, no code runs for it
#define CALFREE_DETAIL_REGISTER(Kind, robot_f, vision_f, learner_f, Class, name, ver, desc) \
  extern "C" __attribute__((                                                                \
      visibility("default"))) constinit const ::calfree::PluginAbi calfree_plugin_abi =     \
      ::calfree::plugin_abi();                                                              \
  extern "C" __attribute__((visibility("default"))) const ::calfree::PluginManifest*        \
  calfree_plugin_manifest() {                                                               \
    static const ::calfree::PluginManifest manifest{                                        \
        ::calfree::PluginKind::Kind,           name,    ver,      desc,                     \
        ::calfree::detail::schema_fn<Class>(), robot_f, vision_f, learner_f,                \
        ::calfree::detail::validator<Class>()};                                             \
    return &manifest;                                                                       \
  }

// Registers a Robot subclass with constructor (const Params&).
#define CALFREE_REGISTER_ROBOT(Class, name, version, description) \
  CALFREE_DETAIL_REGISTER(                                        \
      Robot,                                                      \
      [](const ::calfree::Params& p) -> ::calfree::Robot* {       \
        ::calfree::detail::validate<Class>(p);                    \
        return new Class(p);                                      \
      },                                                          \
      nullptr, nullptr, Class, name, version, description)

// Registers a Vision subclass with constructor (const Params&, const VisionContext&).
#define CALFREE_REGISTER_VISION(Class, name, version, description)                              \
  CALFREE_DETAIL_REGISTER(                                                                      \
      Vision, nullptr,                                                                          \
      [](const ::calfree::Params& p, const ::calfree::VisionContext& c) -> ::calfree::Vision* { \
        ::calfree::detail::validate<Class>(p);                                                  \
        return new Class(p, c);                                                                 \
      },                                                                                        \
      nullptr, Class, name, version, description)

// Registers a Learner subclass with constructor (const Params&).
#define CALFREE_REGISTER_LEARNER(Class, name, version, description) \
  CALFREE_DETAIL_REGISTER(                                          \
      Learner, nullptr, nullptr,                                    \
      [](const ::calfree::Params& p) -> ::calfree::Learner* {       \
        ::calfree::detail::validate<Class>(p);                      \
        return new Class(p);                                        \
      },                                                            \
      Class, name, version, description)
