#include <calfree/plugin.hpp>

#include <cstring>
#include <sstream>

namespace calfree {
namespace {

// a fixed char field of the handshake, which need not end in '\0' when another build wrote it
std::string text(const char* field, std::size_t n) { return {field, strnlen(field, n)}; }

// "0.1.0" -> "0.1": what must match; a patch release keeps the SDK
std::string major_minor(const std::string& v) {
  const auto dot = v.find('.');
  return v.substr(0, dot == std::string::npos ? dot : v.find('.', dot + 1));
}

const char* stdlib_name(std::uint32_t s) {
  return s == 1 ? "libstdc++" : s == 2 ? "libc++" : "another";
}

}  // namespace

const char* to_string(PluginKind kind) {
  switch (kind) {
    case PluginKind::Robot:
      return "robot";
    case PluginKind::Vision:
      return "vision";
    case PluginKind::Learner:
      return "learner";
  }
  return "unknown";
}

PluginFault::PluginFault(PluginKind kind, const std::string& problem)
    : std::runtime_error(std::string(to_string(kind)) + " plugin " + problem),
      kind_(kind),
      problem_(problem) {}

std::string abi_mismatch(const PluginAbi& got) {
  constexpr PluginAbi want = plugin_abi();
  if (got.magic != want.magic)
    return "not a calfree plugin: its '" CALFREE_PLUGIN_ABI_NAME "' is not calfree's handshake";
  if (got.abi_version != want.abi_version)
    return "ABI version " + std::to_string(got.abi_version) + ", this calfree needs " +
           std::to_string(want.abi_version) + ": rebuild the plugin against this SDK";
  const std::string sdk = text(got.sdk_version, sizeof got.sdk_version);
  if (major_minor(sdk) != major_minor(CALFREE_SDK_VERSION))
    return "built against calfree SDK " + sdk +
           ", this calfree is " CALFREE_SDK_VERSION ": rebuild the plugin against this SDK";
  std::ostringstream os;
  auto field = [&](const char* what, std::uint32_t g, std::uint32_t w) {
    if (g != w) os << (os.tellp() > 0 ? ", " : "") << what << " " << g << " (expected " << w << ")";
  };
  // the standard library first: when it differs, it is the cause of the sizes that follow
  if (got.stdlib != want.stdlib)
    os << "standard library " << stdlib_name(got.stdlib) << " (expected "
       << stdlib_name(want.stdlib) << ")";
  field("_GLIBCXX_USE_CXX11_ABI", got.cxx11_abi, want.cxx11_abi);
  field("sizeof(std::string)", got.string_size, want.string_size);
  field("sizeof(std::vector)", got.vector_size, want.vector_size);
  field("sizeof(PluginAbi)", got.size, want.size);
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
  if (os.tellp() == 0) return "";
  os << ": rebuild the plugin against this SDK with the same compiler and standard library";
  const std::string compiler = text(got.compiler, sizeof got.compiler);
  if (compiler != want.compiler)
    os << " (the plugin was built with " << compiler << ", this calfree with " << __VERSION__
       << ")";
  return "ABI handshake mismatch: " + os.str();
}

}  // namespace calfree
