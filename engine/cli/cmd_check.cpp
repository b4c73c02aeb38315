// calfree check --config F: validates the config and its plugins, prints it fully resolved.
#include "commands.hpp"

#include <calfree/engine/episode.hpp>

#include <spdlog/spdlog.h>

#include <optional>

namespace calfree::cli {

void add_check_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    bool json = false;
    bool session = false;
  };
  auto opts = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "check",
      "Validate a config and print it fully resolved (defaults filled in); exit 0 if valid");
  add_config_options(*cmd, opts->config);
  cmd->add_flag("--json", opts->json, "print {valid, fingerprint, plugins} as JSON");
  cmd->add_flag("--session", opts->session,
                "also build the robot, vision and learner once (checks what only the plugins "
                "can check: model files, the cameras seeing the tip)");
  cmd->callback([&runner, opts] {
    runner = [opts] {
      auto setup = load_setup(opts->config);
      std::optional<Vec3> home_tip;
      if (opts->session) {
        engine::Session session = setup->make_session();
        session.robot->home();
        home_tip = session.robot->state().tip_mm;
      }
      const auto warnings = engine::reach_warnings(*setup, home_tip);
      for (const auto& w : warnings) spdlog::warn("{}", w);
      if (opts->json) {
        nlohmann::json plugins;
        for (const char* s : {"robot", "vision", "learner"})
          if (setup->config().sections().count(s))
            plugins[s] = {{"name", setup->plugin(s).name}, {"file", setup->plugin(s).file}};
        print_json({{"valid", true},
                    {"config", setup->config().name()},
                    {"fingerprint", setup->fingerprint()},
                    {"warnings", warnings},
                    {"plugins", plugins}});
      } else {
        std::cout << "# " << setup->config().name() << " (valid; database fingerprint "
                  << setup->fingerprint() << ")\n"
                  << setup->resolved_yaml();
      }
      return 0;
    };
  });
}

}  // namespace calfree::cli
