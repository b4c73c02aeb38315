// calfree conformance [--config F] [--set K=V]... [--json] PLUGIN: the contract checks of
// PLUGIN's kind (engine/conformance.hpp) on PLUGIN made as a job makes it, one line per check.
//
// PLUGIN is a plugin's name (as `calfree plugins` lists it, on the config's plugin path) or a
// plugin file (a path: it contains a '/' or ends in .so), which need be on no path. The config
// gives what the plugin needs besides itself: its own section's keys when the section names it
// (else the plugin's defaults), the robot a vision rides on, the robot and vision a learner runs
// episodes with, the cameras. Exit status 0 when every check passed, 1 when one failed, 2 for
// bad input (config, plugin file, a factory refusing its section).
#include "commands.hpp"

#include <calfree/engine/conformance.hpp>

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>

namespace fs = std::filesystem;

namespace calfree::cli {
namespace {

bool is_file_argument(const std::string& plugin) {
  return plugin.find('/') != std::string::npos ||
         (plugin.size() > 3 && plugin.compare(plugin.size() - 3, 3, ".so") == 0);
}

// A plugin file handed to the loader as if it were on CALFREE_PLUGIN_PATH: a folder of its own
// holding a link calfree-NAME.so to it (the loader scans folders for that name), removed again.
class PluginFileOnPath {
 public:
  PluginFileOnPath(const std::string& file, const std::string& name) {
    std::string dir = (fs::temp_directory_path() / "calfree-conformance-XXXXXX").string();
    if (!::mkdtemp(dir.data())) throw UsageError("conformance: cannot make a temporary folder");
    dir_ = dir;
    fs::create_symlink(file, dir_ / ("calfree-" + name + ".so"));
    const char* old = std::getenv("CALFREE_PLUGIN_PATH");
    ::setenv("CALFREE_PLUGIN_PATH",
             (old && *old ? dir_.string() + ":" + old : dir_.string()).c_str(), 1);
  }
  ~PluginFileOnPath() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  PluginFileOnPath(const PluginFileOnPath&) = delete;
  PluginFileOnPath& operator=(const PluginFileOnPath&) = delete;

 private:
  fs::path dir_;
};

}  // namespace

void add_conformance_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    std::string plugin;
    int episodes = 3;
    int observations = 4;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "conformance",
      "Check that a plugin keeps the contract of its kind (robot, vision, learner): one line "
      "per check");
  add_config_options(*cmd, o->config);
  cmd->add_option("plugin", o->plugin, "the plugin's name, or its file (calfree-NAME.so)")
      ->required();
  cmd->add_option("--episodes", o->episodes, "episodes a learner runs")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--observations", o->observations, "observations a vision takes")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_flag("--json", o->json,
                "print {plugin, kind, file, passed, checks: [{name, passed, detail}]}");
  cmd->callback([&runner, o] {
    runner = [o] {
      // which plugin, of which kind: a file tells by its manifest, a name by the config's path
      std::string name = o->plugin, file;
      std::optional<PluginKind> kind;
      std::optional<PluginFileOnPath> on_path;
      if (is_file_argument(o->plugin)) {
        std::error_code ec;
        if (!fs::is_regular_file(o->plugin, ec))
          throw UsageError("conformance: no plugin file " + o->plugin);
        engine::PluginRegistry probe;
        probe.load_file(o->plugin);
        const engine::PluginInfo& info = *probe.list().front();
        name = info.name;
        file = info.file;
        kind = info.kind;
        // the program's own plugin folder has it already (a plugin built in the tree)
        const fs::path own = fs::weakly_canonical(fs::path(engine::program_dir()) / ".." / "lib" /
                                                  "calfree" / "plugins");
        if (fs::path(file).parent_path() != own) on_path.emplace(file, name);
      } else {
        // the config's plugin path, without the --set overrides (which may be for the plugin
        // in question, while the config names another)
        const auto setup = load_setup({o->config.config, {}});
        const engine::PluginInfo* info = setup->plugins().find(name);
        if (!info)
          throw UsageError("conformance: no plugin '" + name +
                           "' on the plugin path (`calfree plugins` lists them)");
        kind = info->kind;
      }
      const std::string section = to_string(*kind);
      ConfigOptions config = o->config;
      // first: naming another plugin drops the config's keys for the old one, not the --set ones
      config.sets.insert(config.sets.begin(), section + ".plugin=" + name);
      const auto setup = load_setup(config);
      const engine::PluginInfo& info = setup->plugin(section);
      if (!file.empty() && info.file != file)
        throw UsageError("conformance: " + file + ": the name '" + name + "' is taken by " +
                         info.file);

      std::vector<engine::Check> checks;
      if (*kind == PluginKind::Robot) {
        auto robot = setup->make_robot();
        checks = engine::check_robot(*robot);
      } else if (*kind == PluginKind::Vision) {
        auto robot = setup->make_robot();
        auto vision = setup->plugins().make_vision(info, setup->params("vision"),
                                                   VisionContext{setup->rig(), *robot});
        checks = engine::check_vision(*setup, *robot, *vision, o->observations);
      } else {
        engine::Session session = setup->make_session();
        checks = engine::check_learner(*setup, session, o->episodes);
      }

      const bool passed = engine::all_passed(checks);
      int failed = 0;
      for (const auto& c : checks) failed += !c.passed;
      if (o->json) {
        nlohmann::json list = nlohmann::json::array();
        for (const auto& c : checks)
          list.push_back({{"name", c.name}, {"passed", c.passed}, {"detail", c.detail}});
        print_json({{"plugin", name},
                    {"kind", section},
                    {"file", info.file},
                    {"passed", passed},
                    {"checks", list}});
      } else {
        for (const auto& c : checks)
          std::printf("%s %s%s%s\n", c.passed ? "pass" : "FAIL", c.name.c_str(),
                      c.detail.empty() ? "" : ": ", c.detail.c_str());
        const std::string summary =
            passed ? fmt::format("all {} checks passed", checks.size())
                   : fmt::format("{} of {} checks failed", failed, checks.size());
        std::printf("conformance: %s '%s' (%s): %s\n", section.c_str(), name.c_str(),
                    info.file.c_str(), summary.c_str());
      }
      return passed ? 0 : 1;
    };
  });
}

}  // namespace calfree::cli
