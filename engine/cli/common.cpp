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

void print_json(const nlohmann::json& j) { std::cout << j.dump(2) << std::endl; }

}  // namespace calfree::cli
