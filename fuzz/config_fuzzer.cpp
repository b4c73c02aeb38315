// Fuzz target: the config loader as `calfree check` runs it. The input is a config file's text;
// it is parsed (includes resolve against configs/, so `include: sim.yaml` works), every section
// is validated against the schemas of the real plugins (loaded from the program's plugin
// folder) and of the engine, and the resolved config and its fingerprint are printed to memory.
//
// Handled: success, ConfigError (bad input) and PluginError. Anything else is a finding: a crash,
// a sanitizer report, another exception escaping (the program would exit 1 with a foreign
// message instead of FILE:LINE:COL), a hang.
#include <calfree/engine/config.hpp>
#include <calfree/engine/loader.hpp>
#include <calfree/engine/setup.hpp>

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace calfree;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    auto setup = engine::Setup::from_config(
        engine::Config::load_string(text, "fuzz.yaml", CALFREE_CONFIG_DIR));
    const std::string resolved = setup->resolved_yaml();
    const std::string fingerprint = setup->fingerprint();
    if (resolved.empty() || fingerprint.empty()) __builtin_trap();
  } catch (const ConfigError&) {
  } catch (const engine::PluginError&) {
  }
  return 0;
}
