#include <calfree/engine/sections.hpp>
#include <calfree/engine/setup.hpp>
#include <calfree/engine/truth.hpp>
#include <calfree/scene.hpp>

#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace calfree::engine {

extern const char* const kEmbeddedDefaultConfig;  // generated from configs/sim.yaml

const std::string& embedded_default_config() {
  static const std::string text = kEmbeddedDefaultConfig;
  return text;
}

std::shared_ptr<const Setup> Setup::load(const std::string& config_path,
                                         const std::vector<std::string>& sets) {
  if (config_path.empty())
    return from_config(Config::load_string(embedded_default_config(), "<embedded sim.yaml>",
                                           fs::current_path().string(), sets));
  return from_config(Config::load_file(config_path, sets));
}

std::shared_ptr<const Setup> Setup::from_config(Config config) {
  std::shared_ptr<Setup> s(new Setup());
  s->config_ = std::move(config);
  const Config& c = s->config_;
  // every error of the config at once; a part that depends on a bad one is not checked
  ConfigErrors errors;
  auto attempt = [&errors](auto&& f) {
    try {
      f();
    } catch (const ConfigError& e) {
      errors.add(std::current_exception(), e.what());
    } catch (const PluginError& e) {
      errors.add(std::current_exception(), e.what());
    }
  };

  // every top-level name must be a known section
  for (const auto& name : c.sections()) {
    if (name == "plugin_path" || plugin_sections().count(name) || engine_sections().count(name))
      continue;
    std::string known = "plugin_path";
    for (const auto& [k, v] : plugin_sections()) known += ", " + k;
    for (const auto& [k, v] : engine_sections()) known += ", " + k;
    attempt([&] {
      throw ConfigError(c.where(name) + ": unknown section '" + name + "' (known: " + known + ")");
    });
  }

  // plugin_path: a folder or file, or a list of them, relative to the config file
  std::vector<std::string> paths;
  if (c.sections().count("plugin_path")) {
    attempt([&] {
      const Leaf* leaf = c.find("plugin_path");
      std::vector<YAML::Node> items;
      if (leaf && leaf->value.IsScalar()) items.push_back(leaf->value);
      if (leaf && leaf->value.IsSequence())
        for (const auto& n : leaf->value) items.push_back(n);
      if (!leaf || (!leaf->value.IsScalar() && !leaf->value.IsSequence()))
        throw ConfigError(c.where("plugin_path") + ": plugin_path: expected a folder or a list");
      for (const auto& n : items) {
        if (!n.IsScalar())
          throw ConfigError(leaf->where + ": plugin_path: expected folder or file names");
        fs::path path = n.Scalar();
        if (path.is_relative() && !leaf->base_dir.empty()) path = fs::path(leaf->base_dir) / path;
        paths.push_back(path.lexically_normal().string());
      }
    });
  }
  s->plugins_.load_default(paths);

  // plugin sections are validated when present; make_session() needs all three, a command
  // that only moves the robot needs only `robot`. The plugin's own checks (validate) run on a
  // section whose keys all passed, so `check` finds what the constructor would refuse.
  for (const auto& [section, kind] : plugin_sections()) {
    if (!c.sections().count(section)) continue;
    const PluginInfo* info = nullptr;
    attempt([&] {
      const std::string name = c.text(section + ".plugin");
      info = &s->plugins_.require(kind, name, c.find(section + ".plugin")->where);
    });
    if (!info) continue;
    s->section_plugins_[section] = info;
    const std::size_t before = errors.size();
    Params params = c.section(section, info->schema(), {"plugin"}, &errors);
    if (errors.size() == before) attempt([&] { s->plugins_.validate(*info, params); });
    s->params_.emplace(section, std::move(params));
  }
  std::set<std::string> bad;  // engine sections with a bad key
  for (const auto& [section, schema] : engine_sections()) {
    const std::size_t before = errors.size();
    s->params_.emplace(section, c.section(section, schema, {}, &errors));
    if (errors.size() != before)
      bad.insert(section);
    else
      attempt([&] { check_engine_section(section, s->params_.at(section)); });
  }
  if (!bad.count("cameras")) attempt([&] { s->rig_ = make_rig(s->params_.at("cameras")); });
  if (!bad.count("truth"))
    attempt([&] {
      if (const std::string url =
              calfree::load<TruthSection>(s->params_.at(TruthSection::kSection)).url;
          !url.empty())
        check_truth_url(url);
    });
  errors.throw_if_any();
  std::apply(
      [&s](auto&... section) {
        ((section = calfree::load<std::decay_t<decltype(section)>>(
              s->params_.at(std::decay_t<decltype(section)>::kSection))),
         ...);
      },
      s->sections_);
  return s;
}

namespace {
// The hand-eye condition of the paper: both cameras must always see the tip.
void check_cameras_see_tip(const CameraRig& rig, SimScene& scene, const Params& cameras) {
  const char* names[2] = {"a", "b"};
  for (int i = 0; i < 2; ++i) {
    const CameraModel& cam = rig.cameras[i];
    const auto px = cam.project(scene.mount_pose(), scene.tip_marker());
    const std::string label = i == 0 ? "camera A" : "camera B";
    if (!px)
      cameras.fail(
          std::string(names[i]) + ".look_at_mm",
          label + " cannot see the tip: the tip is behind the camera (hand-eye condition)");
    if (!cam.in_image(*px, 2.0)) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "%s cannot see the tip: it would be at (%.0f, %.0f), outside "
                    "the %d x %d image (hand-eye condition)",
                    label.c_str(), px->x(), px->y(), cam.width, cam.height);
      cameras.fail(std::string(names[i]) + ".look_at_mm", buf);
    }
  }
}
}  // namespace

const Params& Setup::params(const std::string& section) const {
  auto it = params_.find(section);
  if (it == params_.end()) throw std::logic_error("no config section '" + section + "'");
  return it->second;
}

const PluginInfo& Setup::plugin(const std::string& section) const {
  auto it = section_plugins_.find(section);
  if (it == section_plugins_.end())
    throw ConfigError(config_.name() + ": missing required section '" + section +
                      "' (with its `plugin: NAME`)");
  return *it->second;
}

std::unique_ptr<Robot> Setup::make_robot() const {
  const PluginInfo& info = plugin("robot");  // first: a missing section is a ConfigError
  auto robot = plugins_.make_robot(info, params("robot"));
  if (SimScene* scene = robot->scene()) check_cameras_see_tip(rig_, *scene, params("cameras"));
  return robot;
}

Session Setup::make_session() const {
  Session s;
  for (const char* section : {"robot", "vision", "learner"})
    plugin(section);  // all sections present before anything is made, the first missing named
  s.robot = make_robot();
  s.vision =
      plugins_.make_vision(plugin("vision"), params("vision"), VisionContext{rig_, *s.robot});
  s.learner = plugins_.make_learner(plugin("learner"), params("learner"));
  if (const auto& truth = section<TruthSection>(); !truth.url.empty())
    s.truth = make_http_truth(truth.url, truth.timeout_s);
  return s;
}

std::string truth_source(const Session& session) {
  if (session.robot && session.robot->scene()) return "simulation";
  return session.truth ? session.truth->source() : "";
}

std::string Setup::fingerprint() const {
  // FNV-1a over the resolved cameras section: the key -> move map depends on the rig and grid,
  // not on which robot backend carries it (a database pretrained in simulation runs on hardware)
  const std::string text = to_yaml("cameras", params("cameras"));
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : text) {
    h ^= ch;
    h *= 1099511628211ULL;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "cameras-%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string Setup::resolved_yaml() const {
  std::ostringstream os;
  for (const auto& [section, kind] : plugin_sections())
    if (section_plugins_.count(section))
      os << to_yaml(section, params(section), plugin(section).name);
  for (const auto& [section, schema] : engine_sections()) os << to_yaml(section, params(section));
  return os.str();
}

}  // namespace calfree::engine
