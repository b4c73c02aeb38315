#include "commands.hpp"

namespace calfree::cli {

void add_config_options(CLI::App& cmd, ConfigOptions& options) {
  cmd.add_option("-c,--config", options.config,
                 "config file (YAML); default: the embedded configs/sim.yaml");
  cmd.add_option("--set", options.sets,
                 "override a config key, KEY=VALUE in YAML syntax (repeatable), e.g. "
                 "--set robot.dynamics=full")
      ->type_name("KEY=VALUE");
}

std::shared_ptr<const engine::Setup> load_setup(const ConfigOptions& options) {
  return engine::Setup::load(options.config, options.sets);
}

// Bytes that are not UTF-8 (a Latin-1 file name, a meta value of a foreign file) print as U+FFFD
// instead of aborting the command with nlohmann's type_error.
void print_json(const nlohmann::json& j) {
  std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
}

}  // namespace calfree::cli
