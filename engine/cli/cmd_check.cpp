// calfree check --config F: validates the config and its plugins, prints it fully resolved.
// --session builds the rig and explains it at home (engine::explain_rig): as YAML comments before
// the resolved config, or the JSON's `rig`.
#include "commands.hpp"

#include <calfree/engine/episode.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <optional>
#include <string>

namespace calfree::cli {

namespace {

std::string mm_text(const Vec3& v) {
  return fmt::format("({:g}, {:g}, {:g})", v.x(), v.y(), v.z());
}

// "(160.0, 120.0) px", "behind the camera", "outside, past the left edge (-35.2, 120.0) px"
std::string point_text(const engine::ImagePoint& p) {
  if (!p.in_front) return p.where;
  const std::string px = fmt::format("({:.1f}, {:.1f}) px", p.px.x(), p.px.y());
  return p.where == "in the image" ? px : p.where + " " + px;
}

nlohmann::json point_json(const engine::ImagePoint& p) {
  nlohmann::json j = {{"where", p.where}};
  j["px"] = p.in_front ? nlohmann::json{p.px.x(), p.px.y()} : nlohmann::json();
  return j;
}

nlohmann::json rig_json(const engine::RigReport& r) {
  nlohmann::json corners = nlohmann::json::array();
  for (int k = 0; k < 8; ++k)
    corners.push_back({{"mm", to_json(r.corners_mm[k])},
                       {"a", point_json(r.corners[k][0])},
                       {"b", point_json(r.corners[k][1])}});
  return {{"tip_mm", to_json(r.tip_mm)},
          {"tip", {{"a", point_json(r.tip[0])}, {"b", point_json(r.tip[1])}}},
          {"hand_eye", r.hand_eye},
          {"corners", corners},
          {"grid", r.grid},
          {"seen_share", {{"a", r.seen_share[0]}, {"b", r.seen_share[1]}}},
          {"view_share", r.view_share},
          {"reach_share", r.reach_share},
          {"usable_share", r.usable_share},
          {"reach_limits", r.reach_limits}};
}

// Text: comments before the resolved YAML, so the output stays valid YAML; JSON has `rig`.
void print_rig(const engine::RigReport& r, bool json) {
  if (json) return;
  std::printf("# rig at home: tip marker at %s mm\n", mm_text(r.tip_mm).c_str());
  std::printf("#   tip: camera A %s, camera B %s: %s\n", point_text(r.tip[0]).c_str(),
              point_text(r.tip[1]).c_str(),
              r.hand_eye ? "both cameras see it (hand-eye condition holds)"
                         : "not both cameras see it (hand-eye condition fails)");
  for (int k = 0; k < 8; ++k)
    std::printf("#   targets corner %s mm: camera A %s, camera B %s\n",
                mm_text(r.corners_mm[k]).c_str(), point_text(r.corners[k][0]).c_str(),
                point_text(r.corners[k][1]).c_str());
  std::printf(
      "#   targets box in view of both cameras: %.0f %% (of %d x %d x %d points; camera A "
      "%.0f %%, camera B %.0f %%)\n",
      100 * r.view_share, r.grid, r.grid, r.grid, 100 * r.seen_share[0], 100 * r.seen_share[1]);
  std::printf("#   within one move of home (%s): %.0f %%; in view and within one move: %.0f %%\n",
              r.reach_limits.empty() ? "no limit known" : r.reach_limits.c_str(),
              100 * r.reach_share, 100 * r.usable_share);
}

}  // namespace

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
  cmd->add_flag("--json", opts->json, "print {valid, fingerprint, warnings, plugins, rig} as JSON");
  cmd->add_flag("--session", opts->session,
                "also build the robot, vision and learner once (checks what only the plugins "
                "can check: model files, the cameras seeing the tip) and, in simulation, say "
                "where the tip and the targets box's corners land in both images at home and "
                "what share of the box both cameras see and one move reaches; refuses a box "
                "no part of which both cameras see");
  cmd->callback([&runner, opts] {
    runner = [opts] {
      auto setup = load_setup(opts->config);
      std::optional<Vec3> home_tip;
      std::optional<engine::RigReport> rig;
      if (opts->session) {
        engine::Session session = setup->make_session();
        session.robot->home();
        home_tip = session.robot->state().tip_mm;
        // where the simulated scene says the cameras look (hardware has no such account)
        if (SimScene* scene = session.robot->scene())
          rig = engine::explain_rig(*setup, *scene, *home_tip);
      }
      const auto warnings = engine::reach_warnings(*setup, home_tip);
      for (const auto& w : warnings) spdlog::warn("{}", w);
      if (rig) print_rig(*rig, opts->json);
      // a rig whose cameras see none of the box cannot draw or reach a single target
      if (rig && rig->view_share == 0)
        setup->params("targets").fail(
            "min_mm", fmt::format("no part of the targets box is in view of both cameras from "
                                  "home (camera A sees {:.0f} % of it, camera B {:.0f} %)",
                                  100 * rig->seen_share[0], 100 * rig->seen_share[1]));
      if (opts->json) {
        nlohmann::json plugins;
        for (const char* s : {"robot", "vision", "learner"})
          if (setup->config().sections().count(s))
            plugins[s] = {{"name", setup->plugin(s).name}, {"file", setup->plugin(s).file}};
        print_json({{"valid", true},
                    {"config", setup->config().name()},
                    {"fingerprint", setup->fingerprint()},
                    {"warnings", warnings},
                    {"plugins", plugins},
                    {"rig", rig ? rig_json(*rig) : nlohmann::json()}});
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
