// The plugin ABI: a plugin is a shared library exporting one C entry point,
// `calfree_plugin_manifest`, that returns a PluginManifest. The engine's loader checks the ABI
// version and the sizeof/alignof handshake before it calls anything else, then reads the kind,
// name, version, schema and factory.
//
// A plugin author writes a class and registers it with one macro:
//
//   class PointRobot : public calfree::Robot {
//    public:
//     static calfree::Schema schema();                 // the config keys it accepts
//     static void validate(const calfree::Params& p);  // optional: checks across keys
//     explicit PointRobot(const calfree::Params& p);   // gets its own validated section
//     ...
//   };
//   CALFREE_REGISTER_ROBOT(PointRobot, "point", "1.0.0", "A point whose tip follows commands")
//
// Vision classes take (const Params&, const VisionContext&); learner classes take
// (const Params&). The factory may throw (ConfigError for a bad value, anything else for a
// failure); the loader reports it with the plugin's file and exits with status 2.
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
#include <calfree/vision.hpp>

#include <cstdint>
#include <string>

namespace calfree {

// Bumped whenever an SDK type changes layout or a virtual method is added or reordered.
// 5: Environment takes a GroundTruth; 6: MarkerSighting::why (a std::string) says why a marker is
// not seen, so messages can name the camera, the marker and the reason; 7: PluginManifest::validate
inline constexpr std::uint32_t kAbiVersion = 7;

enum class PluginKind : std::uint32_t { Robot = 1, Vision = 2, Learner = 3 };
const char* to_string(PluginKind kind);

// Sizes and alignments of the types that cross the plugin boundary, as the plugin was compiled.
// The loader compares them with its own: a mismatch means the plugin was built against another
// SDK or with another standard library, and calling into it would corrupt memory.
struct AbiHandshake {
  std::uint32_t robot_size, robot_align;
  std::uint32_t vision_size, vision_align;
  std::uint32_t learner_size, learner_align;
  std::uint32_t params_size, params_align;
  std::uint32_t observation_size, move_result_size, episode_result_size;
  std::uint32_t string_size, vector_size;
  std::uint32_t cxx11_abi;  // _GLIBCXX_USE_CXX11_ABI
  friend bool operator==(const AbiHandshake&, const AbiHandshake&) = default;
};

constexpr AbiHandshake abi_handshake() {
  return AbiHandshake{sizeof(Robot),
                      alignof(Robot),
                      sizeof(Vision),
                      alignof(Vision),
                      sizeof(Learner),
                      alignof(Learner),
                      sizeof(Params),
                      alignof(Params),
                      sizeof(Observation),
                      sizeof(MoveResult),
                      sizeof(EpisodeResult),
                      sizeof(std::string),
                      sizeof(std::vector<int>),
#ifdef _GLIBCXX_USE_CXX11_ABI
                      static_cast<std::uint32_t>(_GLIBCXX_USE_CXX11_ABI)
#else
                      0u
#endif
  };
}

struct PluginManifest {
  std::uint32_t abi_version;  // kAbiVersion the plugin was built with
  AbiHandshake handshake;     // abi_handshake() as the plugin was built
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
// Runs the class's validate, if any, before the constructor.
template <typename Class>
void validate(const Params& p) {
  if constexpr (requires { Class::validate(p); }) Class::validate(p);
}
}  // namespace detail

}  // namespace calfree

#define CALFREE_PLUGIN_ENTRY_NAME "calfree_plugin_manifest"

#define CALFREE_DETAIL_REGISTER(Kind, robot_f, vision_f, learner_f, Class, name, ver, desc) \
  extern "C" __attribute__((visibility("default"))) const ::calfree::PluginManifest*        \
  calfree_plugin_manifest() {                                                               \
    static const ::calfree::PluginManifest manifest{::calfree::kAbiVersion,                 \
                                                    ::calfree::abi_handshake(),             \
                                                    ::calfree::PluginKind::Kind,            \
                                                    name,                                   \
                                                    ver,                                    \
                                                    desc,                                   \
                                                    &Class::schema,                         \
                                                    robot_f,                                \
                                                    vision_f,                               \
                                                    learner_f,                              \
                                                    ::calfree::detail::validator<Class>()}; \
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
