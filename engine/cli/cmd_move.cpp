// calfree move --by DX,DY,DZ | --home: moves the robot of a config once and prints the result.
// For bringing up a backend (a new plugin, the serial line to a real arm) before learning.
#include "commands.hpp"

#include <calfree/robot.hpp>

#include <cstdio>
#include <sstream>

namespace calfree::cli {

Vec3 parse_vec3(const std::string& text, const std::string& option) {
  std::stringstream ss(text);
  Vec3 v;
  char comma = 0;
  if (!(ss >> v.x() >> comma >> v.y() >> comma >> v.z()) || !(ss >> std::ws).eof() ||
      !v.allFinite())
    throw UsageError(option + ": expected three numbers X,Y,Z in mm, got '" + text + "'");
  return v;
}

nlohmann::json to_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

void add_move_command(CLI::App& app, Runner& runner) {
  struct Options {
    ConfigOptions config;
    std::string by;
    bool home = false;
    bool json = false;
  };
  auto opts = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("move", "Move the robot of a config once and print the result");
  add_config_options(*cmd, opts->config);
  auto* by = cmd->add_option("--by", opts->by, "tip displacement DX,DY,DZ in mm, base frame");
  auto* home = cmd->add_flag("--home", opts->home, "move to the home pose instead");
  by->excludes(home);
  cmd->add_flag("--json", opts->json, "print {status, tip_mm, commanded_mm, message} as JSON");
  cmd->callback([&runner, opts] {
    runner = [opts] {
      if (opts->by.empty() && !opts->home) throw UsageError("move: give --by DX,DY,DZ or --home");
      const Vec3 delta = opts->home ? Vec3::Zero() : parse_vec3(opts->by, "--by");
      auto setup = load_setup(opts->config);
      auto robot = setup->make_robot();
      const Vec3 before = robot->state().tip_mm;
      const MoveResult r = opts->home ? robot->home() : robot->move_by(delta);
      robot->stop();
      if (opts->json) {
        print_json({{"status", to_string(r.status)},
                    {"before_mm", to_json(before)},
                    {"tip_mm", to_json(r.tip_mm)},
                    {"commanded_mm", to_json(r.commanded_mm)},
                    {"message", r.message}});
      } else {
        std::printf("%s: tip (%.2f, %.2f, %.2f) -> (%.2f, %.2f, %.2f) mm%s%s\n",
                    to_string(r.status), before.x(), before.y(), before.z(), r.tip_mm.x(),
                    r.tip_mm.y(), r.tip_mm.z(), r.message.empty() ? "" : ": ", r.message.c_str());
      }
      return r.ok() ? 0 : 1;
    };
  });
}

}  // namespace calfree::cli
