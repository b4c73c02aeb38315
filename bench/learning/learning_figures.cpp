// learning_figures: the learning figures of the note, measured on the mock robot with the
// projected vision (the learner test rig: cameras behind and beside the tip, looking forward).
//
//   learning_figures cold      [--runs 200] [--seed 1] [--paper] [--set KEY=VALUE ...]
//                              [--max-moves 300]
//       cold SPSA (learner `spsa`, empty database) on `runs` seeded targets in
//       x [600, 900], y [-200, 200], z [450, 750] mm, the arm at home (450, 0, 600): success
//       rate, moves, observations, tip error.
//   learning_figures patterns  [--episodes 1000] [--seed 1] [--paper] [--set ...] [--visited]
//       a learning run of neighbour_spsa (samples merged after every episode, as the engine
//       does), then database_only on 200 fresh targets with the learned table: moves per
//       pattern, the share of each pattern per block of 100 episodes, cells learned.
//
// --robot bullet_pa10 --vision rendered: the simulated PA-10 and rendered cameras instead.
// --paper: the paper's gains c = 30 mm, alpha = 2.0 mm^2/px, no decay, no step limit, instead of
// the tuned defaults. --set overrides a learner key (spsa.alpha=40). --json: one JSON document.
#include <calfree/database.hpp>
#include <calfree/environment.hpp>
#include <calfree/learner.hpp>

#include "support.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

namespace calfree {
namespace {

struct Args {
  std::string experiment = "cold";
  int runs = 200;
  int episodes = 1000;
  std::uint64_t seed = 1;
  bool paper = false;
  bool visited = false;
  bool json = false;
  std::string robot = "mock", vision = "projected";
  int max_moves = 300;  // the Environment's budget per episode (observations: twice that)
  std::map<std::string, std::string> sets;
};

// A value for key `key` of the learner's schema, typed as the schema says.
ParamValue typed(const Schema& schema, const std::string& key, const std::string& text) {
  for (const ParamSpec& s : schema) {
    if (s.key != key) continue;
    switch (s.type) {
      case ParamType::Bool:
        return text == "true" || text == "1";
      case ParamType::Int:
        return static_cast<std::int64_t>(std::stoll(text));
      case ParamType::Number:
        return std::stod(text);
      default:
        return text;
    }
  }
  throw std::invalid_argument("no learner key " + key);
}

std::map<std::string, ParamValue> overrides(const std::string& plugin, const Args& a) {
  const Schema schema = test::load_plugin(plugin).schema();
  std::map<std::string, ParamValue> o;
  auto has = [&](const std::string& k) {
    return std::any_of(schema.begin(), schema.end(),
                       [&](const ParamSpec& s) { return s.key == k; });
  };
  if (a.paper && has("spsa.c_mm")) {
    o["spsa.c_mm"] = 30.0;
    o["spsa.alpha"] = 2.0;
    o["spsa.decay"] = false;
    o["spsa.max_step_mm"] = 0.0;
  }
  if (a.visited && has("learn_visited")) o["learn_visited"] = true;
  for (const auto& [k, v] : a.sets)
    if (has(k)) o[k] = typed(schema, k, v);
  return o;
}

Vec3 draw_target(std::uint64_t seed, std::uint64_t i) {
  Rng rng(episode_seed(seed, i));
  std::uniform_real_distribution<double> x(600, 900), y(-200, 200), z(450, 750);
  const double tx = x(rng), ty = y(rng), tz = z(rng);  // in this order on every platform
  return Vec3(tx, ty, tz);
}

struct Rig {
  explicit Rig(const Args& a)
      : robot(test::make_robot(a.robot)),
        vision(test::make_vision(a.vision, VisionContext{rig, *robot})) {}
  CameraRig rig = test::test_rig();
  std::unique_ptr<Robot> robot;
  std::unique_ptr<Vision> vision;
};

EpisodeResult episode(Rig& r, Learner& learner, const Database& db, const Vec3& target,
                      std::uint64_t seed, int max_moves) {
  r.robot->home();
  r.robot->scene()->set_target(target);
  Environment env(*r.robot, *r.vision, r.rig, EpisodeLimits{max_moves, 2 * max_moves});
  Rng rng(seed);
  try {
    return learner.run(env, db, rng);
  } catch (const EpisodeStopped& e) {
    EpisodeResult res;
    res.message = e.what();
    res.moves = env.moves();
    res.observations = env.observations();
    return res;
  }
}

struct Summary {
  int n = 0, ok = 0;
  std::vector<double> moves, moves_ok, observations, error_ok, error;
  void add(const EpisodeResult& e) {
    ++n;
    ok += e.success;
    moves.push_back(e.moves);
    observations.push_back(e.observations);
    if (e.moves > 0 && std::isfinite(e.tip_error_mm)) error.push_back(e.tip_error_mm);
    if (e.success) {
      moves_ok.push_back(e.moves);
      error_ok.push_back(e.tip_error_mm);
    }
  }
};

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

nlohmann::json to_json(const Summary& s) {
  return {{"episodes", s.n},
          {"success", s.ok},
          {"success_rate", s.n ? static_cast<double>(s.ok) / s.n : 0.0},
          {"moves_mean", mean(s.moves)},
          {"moves_median", median(s.moves)},
          {"moves_mean_success", mean(s.moves_ok)},
          {"moves_median_success", median(s.moves_ok)},
          {"observations_mean", mean(s.observations)},
          {"tip_error_mm_mean_success", mean(s.error_ok)},
          {"tip_error_mm_mean_moved", mean(s.error)}};
}

void print(const std::string& label, const Summary& s) {
  std::printf(
      "%-12s n %4d  success %5.1f %%  moves mean %6.1f median %5.1f (successful: %6.1f / %5.1f)  "
      "obs mean %6.1f  tip error %5.1f mm (successful), %5.1f mm (all that moved)\n",
      label.c_str(), s.n, s.n ? 100.0 * s.ok / s.n : 0.0, mean(s.moves), median(s.moves),
      mean(s.moves_ok), median(s.moves_ok), mean(s.observations), mean(s.error_ok), mean(s.error));
}

int cold(const Args& a) {
  Rig r(a);
  auto learner = test::make_learner("spsa", overrides("spsa", a));
  Database empty;
  Summary s;
  std::map<std::string, int> failures;
  for (int i = 0; i < a.runs; ++i) {
    const EpisodeResult e = episode(r, *learner, empty, draw_target(a.seed, i),
                                    episode_seed(a.seed + 1, i), a.max_moves);
    s.add(e);
    if (!e.success) {
      std::string why = e.message;  // numbers out, so like failures count together
      for (char& ch : why)
        if (ch >= '0' && ch <= '9') ch = '#';
      ++failures[why];
    }
  }
  if (a.json) {
    nlohmann::json j = to_json(s);
    j["failures"] = failures;
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  print("cold spsa", s);
  for (const auto& [why, n] : failures) std::printf("  failed %4d: %s\n", n, why.c_str());
  return 0;
}

int patterns(const Args& a) {
  Rig r(a);
  auto learner = test::make_learner("neighbour_spsa", overrides("neighbour_spsa", a));
  Database db;
  std::map<Pattern, Summary> by_pattern;
  nlohmann::json blocks = nlohmann::json::array();
  std::map<Pattern, int> block_count;
  Summary block;
  for (int i = 0; i < a.episodes; ++i) {
    const EpisodeResult e =
        episode(r, *learner, db, draw_target(a.seed, i), episode_seed(a.seed + 1, i), a.max_moves);
    for (const Sample& s : e.samples) db.add(s, i + 1);
    by_pattern[e.pattern].add(e);
    ++block_count[e.pattern];
    block.add(e);
    if ((i + 1) % 100 == 0) {
      blocks.push_back({{"episodes", i + 1},
                        {"hit", block_count[Pattern::Hit]},
                        {"neighbour", block_count[Pattern::Neighbour]},
                        {"cold", block_count[Pattern::Cold]},
                        {"success", block.ok},
                        {"moves_mean", mean(block.moves)},
                        {"cells", db.size()}});
      block_count.clear();
      block = Summary{};
    }
  }
  // the learned table in real-time mode, on fresh targets
  auto rt = test::make_learner("database_only", overrides("database_only", a));
  std::map<Pattern, Summary> realtime;
  for (int i = 0; i < 200; ++i) {
    const EpisodeResult e = episode(r, *rt, db, draw_target(a.seed + 7, i), 0, a.max_moves);
    realtime[e.pattern].add(e);
  }
  int half_hits = -1;  // episodes until a block of 100 is half hits
  for (const auto& b : blocks)
    if (half_hits < 0 && b["hit"].get<int>() >= 50) half_hits = b["episodes"].get<int>();
  Summary all;
  for (const auto& [p, s] : by_pattern)
    for (std::size_t i = 0; i < s.moves.size(); ++i) all.moves.push_back(s.moves[i]);
  if (a.json) {
    nlohmann::json j;
    j["episodes_to_half_hits"] = half_hits;
    j["moves_mean"] = mean(all.moves);
    for (const auto& [p, s] : by_pattern) j["patterns"][to_string(p)] = to_json(s);
    j["blocks"] = blocks;
    j["cells"] = db.size();
    j["samples"] = db.samples();
    for (const auto& [p, s] : realtime) j["database_only"][to_string(p)] = to_json(s);
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("neighbour_spsa, %d episodes%s: %zu cells, %lld samples\n", a.episodes,
              a.sets.count("learn_visited")
                  ? (" (learn_visited " + a.sets.at("learn_visited") + ")").c_str()
                  : " (learn_visited by default)",
              db.size(), static_cast<long long>(db.samples()));
  for (const auto& [p, s] : by_pattern) print(std::string("  ") + to_string(p), s);
  std::printf(
      "  all episodes: moves mean %.1f; first block of 100 with half hits ends at episode "
      "%d\n",
      mean(all.moves), half_hits);
  std::printf("  per 100 episodes: hit / neighbour / cold, success, mean moves, cells\n");
  for (const auto& b : blocks)
    std::printf("  %5d  %3d / %3d / %3d  %3d  %6.1f  %6zu\n", b["episodes"].get<int>(),
                b["hit"].get<int>(), b["neighbour"].get<int>(), b["cold"].get<int>(),
                b["success"].get<int>(), b["moves_mean"].get<double>(),
                b["cells"].get<std::size_t>());
  std::printf("database_only on 200 fresh targets:\n");
  for (const auto& [p, s] : realtime) print(std::string("  ") + to_string(p), s);
  return 0;
}

}  // namespace
}  // namespace calfree

int main(int argc, char** argv) {
  calfree::Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "cold" || arg == "patterns")
      a.experiment = arg;
    else if (arg == "--runs")
      a.runs = std::stoi(next());
    else if (arg == "--episodes")
      a.episodes = std::stoi(next());
    else if (arg == "--seed")
      a.seed = std::stoull(next());
    else if (arg == "--paper")
      a.paper = true;
    else if (arg == "--max-moves")
      a.max_moves = std::stoi(next());
    else if (arg == "--robot")
      a.robot = next();
    else if (arg == "--vision")
      a.vision = next();
    else if (arg == "--visited")
      a.visited = true;
    else if (arg == "--json")
      a.json = true;
    else if (arg == "--set") {
      const std::string kv = next();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw std::invalid_argument("--set needs KEY=VALUE");
      a.sets[kv.substr(0, eq)] = kv.substr(eq + 1);
    } else {
      std::fprintf(stderr,
                   "usage: learning_figures cold|patterns [--runs N] [--episodes N] "
                   "[--seed S] [--paper] [--visited] [--set KEY=VALUE] [--max-moves N] "
                   "[--robot mock|bullet_pa10] [--vision projected|rendered] [--json]\n");
      return 2;
    }
  }
  return a.experiment == "cold" ? calfree::cold(a) : calfree::patterns(a);
}
