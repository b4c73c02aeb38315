// calfree plugins [--json]: every plugin the loader finds, with kind, name, version and file.
#include "commands.hpp"

#include <cstdio>

namespace calfree::cli {

void add_plugins_command(CLI::App& app, Runner& runner) {
  struct Options {
    bool json = false;
    std::vector<std::string> paths;
  };
  auto opts = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("plugins", "List the plugins found: kind, name, version, file");
  cmd->add_flag("--json", opts->json, "print a JSON array of {kind, name, version, file}");
  cmd->add_option("--plugin-path", opts->paths, "extra plugin folder or file (repeatable)");
  cmd->callback([&runner, opts] {
    runner = [opts] {
      engine::PluginRegistry registry;
      registry.load_default(opts->paths);
      const auto list = registry.list();
      if (opts->json) {
        nlohmann::json out = nlohmann::json::array();
        for (const auto* p : list)
          out.push_back({{"kind", to_string(p->kind)},
                         {"name", p->name},
                         {"version", p->version},
                         {"file", p->file}});
        print_json(out);
        return 0;
      }
      if (list.empty()) std::printf("no plugins found\n");
      for (const auto* p : list)
        std::printf("%-8s %-16s %-8s %s\n    %s\n", to_string(p->kind), p->name.c_str(),
                    p->version.c_str(), p->file.c_str(), p->description.c_str());
      return 0;
    };
  });
}

}  // namespace calfree::cli
