// calfree plugins [--config F] [--json]: every plugin the loader finds (with a config, as that
// config's plugin_path finds them), with kind, name, version, file and description; --json adds
// each plugin's config keys (its schema: key, type, default, unit, range as the reference prints
// it, min, max, choices, doc).
#include "commands.hpp"

#include <cmath>
#include <cstdio>
#include <variant>

namespace calfree::cli {
namespace {

nlohmann::json value_json(const ParamValue& v) {
  return std::visit([](const auto& x) { return nlohmann::json(x); }, v);
}

nlohmann::json schema_json(const Schema& schema) {
  nlohmann::json keys = nlohmann::json::array();
  for (const ParamSpec& s : schema) {
    nlohmann::json k = {{"key", s.key},
                        {"type", to_string(s.type)},
                        {"default", s.fallback ? value_json(*s.fallback) : nlohmann::json()},
                        {"required", !s.fallback.has_value()},
                        {"unit", s.unit},
                        {"doc", s.doc}};
    if (const std::string range = range_text(s); !range.empty()) k["range"] = range;
    if (std::isfinite(s.min)) k["min"] = s.min;
    if (std::isfinite(s.max)) k["max"] = s.max;
    if (!s.choices.empty()) k["choices"] = s.choices;
    keys.push_back(std::move(k));
  }
  return keys;
}

}  // namespace

void add_plugins_command(CLI::App& app, Runner& runner) {
  struct Options {
    bool json = false;
    std::vector<std::string> paths;
    std::string config;
  };
  auto opts = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "plugins", "List the plugins found: kind, name, version, file, description (and keys)");
  cmd->add_flag("--json", opts->json,
                "print a JSON array of {kind, name, version, file, description, schema}");
  cmd->add_option("--plugin-path", opts->paths, "extra plugin folder or file (repeatable)");
  cmd->add_option("--config", opts->config,
                  "the plugins as this config finds them (its plugin_path as well); the config "
                  "must load");
  cmd->callback([&runner, opts] {
    runner = [opts] {
      engine::PluginRegistry own;
      std::shared_ptr<const engine::Setup> setup;
      if (!opts->config.empty()) {
        if (!opts->paths.empty())
          throw UsageError(
              "plugins: --config and --plugin-path exclude each other (put the "
              "folder in the config's plugin_path)");
        setup = load_setup(ConfigOptions{opts->config, {}});
      } else {
        own.load_default(opts->paths);
      }
      const engine::PluginRegistry& registry = setup ? setup->plugins() : own;
      const auto list = registry.list();
      if (opts->json) {
        nlohmann::json out = nlohmann::json::array();
        for (const auto* p : list)
          out.push_back({{"kind", to_string(p->kind)},
                         {"name", p->name},
                         {"version", p->version},
                         {"file", p->file},
                         {"description", p->description},
                         {"schema", schema_json(p->schema())}});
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
