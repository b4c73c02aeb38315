// pretrain_bench: end-to-end pretraining throughput, the real thing (engine library, the plugins
// of the build, configs/sim.yaml), with 1 and with 2 worker threads measured alternately in one
// run, so the 2-thread / 1-thread ratio compares runs made under the same machine load.
//
//   build/bin/pretrain_bench [--episodes 1500] [--rendered-episodes 40] [--reps 3]
//                            [--threads 1,2] [--vision projected,rendered] [--set KEY=VALUE]...
//                            [--config FILE] [--json] [--json-file FILE]
//
// Every run pretrains a new, empty database (in a temporary folder) from the same seed, so each
// thread count does the same episodes; the databases of the thread counts are compared cell by
// cell (pretraining is bit-identical for any thread count). Per vision and thread count it prints
// the median episodes per second (wall clock, what `calfree pretrain --json` reports) and CPU
// milliseconds per episode (this process's user + system time), and per vision the ratio of the
// medians, the 2-thread one over the 1-thread one, with the ratio of each repetition's adjacent
// pair of runs beside it. "Cores used" (CPU seconds over wall seconds of a run) tells a busy
// machine from a program that does not scale: 2 threads that get two cores use about 2.
//   projected: pretrain.vision = projected (the default; no rendering)
//   rendered:  --set pretrain.vision=rendered (both cameras rendered with OSMesa and detected)
// With both visions, projected also runs the rendered runs' episodes (the same first
// --rendered-episodes episodes from empty, so the same mix of cold and database episodes), and
// "rendered / projected" compares those: episodes from empty are dearer than later ones, so
// 1500 projected episodes against a few rendered ones would flatter projected.
#include <calfree/engine/runs.hpp>
#include <calfree/engine/setup.hpp>
#include <calfree/learning/database_tools.hpp>

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

namespace {

using namespace calfree;

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string cells_csv(const std::string& path) {
  std::ostringstream os;
  write_csv(DatabaseFile::open_existing(path).load(), os);
  return os.str();
}

struct Run {
  int threads = 1;
  double episodes_per_s = 0, cpu_ms_per_episode = 0, wall_s = 0, cores_used = 0;
  std::int64_t cells = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calfree pretraining throughput: 1 and 2 threads, alternately, in one run"};
  std::int64_t episodes = 1500, rendered_episodes = 1500;
  int reps = 3;
  std::vector<int> threads = {1, 2};
  std::vector<std::string> visions = {"projected", "rendered"}, sets;
  std::string config = std::string(CALFREE_CONFIGS) + "/sim.yaml", json_file;
  bool json = false;
  app.add_option("--episodes", episodes, "episodes per run, projected cameras")
      ->capture_default_str();
  app.add_option("--rendered-episodes", rendered_episodes, "episodes per run, rendered cameras")
      ->capture_default_str();
  app.add_option("--reps", reps, "repetitions (each runs every thread count once)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "thread counts, run in this order")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--vision", visions, "pretrain.vision values: projected, rendered")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--set", sets, "a config override, KEY=VALUE (repeatable)");
  app.add_option("--config", config, "config file")->capture_default_str();
  app.add_flag("--json", json, "print the figures as JSON instead of the table");
  app.add_option("--json-file", json_file, "also write the JSON here");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  const auto dir = std::filesystem::temp_directory_path() /
                   ("calfree-pretrain-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  nlohmann::json out;
  out["config"] = config;
  out["nproc"] = std::thread::hardware_concurrency();
  out["reps"] = reps;
  int status = 0;
  try {
    // (vision, episodes) of each set of runs
    std::vector<std::pair<std::string, std::int64_t>> jobs;
    const bool both = std::count(visions.begin(), visions.end(), "projected") &&
                      std::count(visions.begin(), visions.end(), "rendered");
    for (const std::string& vision : visions) {
      jobs.emplace_back(vision, vision == "rendered" ? rendered_episodes : episodes);
      if (vision == "projected" && both && episodes != rendered_episodes)
        jobs.emplace_back(vision, rendered_episodes);
    }
    std::map<std::pair<std::string, std::int64_t>, std::map<int, double>> medians;
    for (const auto& [vision, n] : jobs) {
      std::vector<std::string> s = sets;
      s.push_back("pretrain.vision=" + vision);
      const auto setup = engine::Setup::load(config, s);
      std::map<int, std::vector<Run>> runs;
      std::map<int, std::string> cells;  // first database of each thread count
      bool identical = true;
      int k = 0;
      for (int r = 0; r < reps; ++r)
        for (int t : threads) {
          const std::string path = (dir / ("run-" + std::to_string(k++) + ".db")).string();
          engine::PretrainOptions o;
          o.episodes = n;
          o.threads = t;
          o.db_path = path;
          o.quiet = true;
          const std::atomic<bool> stop{false};
          const double c0 = cpu_s();
          const engine::PretrainSummary sum = engine::pretrain(*setup, o, stop);
          Run run;
          run.threads = sum.threads;
          run.wall_s = sum.wall_s;
          run.episodes_per_s = sum.episodes_per_s;
          const double cpu = cpu_s() - c0;
          run.cpu_ms_per_episode = 1000 * cpu / static_cast<double>(sum.episodes);
          run.cores_used = sum.wall_s > 0 ? cpu / sum.wall_s : 0;
          run.cells = sum.cells;
          runs[t].push_back(run);
          const std::string csv = cells_csv(path);
          if (!cells.count(t)) cells[t] = csv;
          identical = identical && csv == cells.begin()->second;
          for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(path + ext);
          if (!json)
            std::fprintf(stderr, "  %s, %d thread%s, repetition %d: %.1f episodes/s\n",
                         vision.c_str(), t, t == 1 ? "" : "s", r + 1, run.episodes_per_s);
        }
      nlohmann::json v;
      v["vision"] = vision;
      v["episodes"] = n;
      v["databases_identical"] = identical;
      for (int t : threads) {
        std::vector<double> eps, cpu, cores;
        for (const Run& run : runs[t]) {
          eps.push_back(run.episodes_per_s);
          cpu.push_back(run.cpu_ms_per_episode);
          cores.push_back(run.cores_used);
        }
        nlohmann::json j;
        j["threads"] = t;
        j["episodes_per_s"] = eps;
        j["median_episodes_per_s"] = median(eps);
        medians[{vision, n}][t] = median(eps);
        j["median_cpu_ms_per_episode"] = median(cpu);
        j["median_cores_used"] = median(cores);
        j["cells"] = runs[t].front().cells;
        v["runs"].push_back(j);
      }
      if (runs.count(1) && runs.count(2)) {
        std::vector<double> pair;
        for (int r = 0; r < reps; ++r)
          pair.push_back(runs[2][r].episodes_per_s / runs[1][r].episodes_per_s);
        v["ratio_2_over_1"] = median(v["runs"][1]["episodes_per_s"].get<std::vector<double>>()) /
                              median(v["runs"][0]["episodes_per_s"].get<std::vector<double>>());
        v["ratio_per_repetition"] = pair;
      }
      if (!identical) status = 1;
      out["visions"].push_back(v);
    }
    if (both) {
      nlohmann::json r;
      r["episodes"] = rendered_episodes;
      for (int t : threads)
        r["ratio"][std::to_string(t)] = medians[{"rendered", rendered_episodes}][t] /
                                        medians[{"projected", rendered_episodes}][t];
      out["rendered_over_projected"] = r;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pretrain_bench: %s\n", e.what());
    status = 2;
  }
  std::filesystem::remove_all(dir);
  if (status == 2) return status;

  if (!json_file.empty()) std::ofstream(json_file) << out.dump(2) << "\n";
  if (json) {
    std::cout << out.dump(2) << "\n";
    return status;
  }
  std::printf("pretraining throughput (%s, %d repetitions, %u cores)\n", config.c_str(), reps,
              std::thread::hardware_concurrency());
  std::printf("%-10s %8s %9s %16s %15s %11s\n", "vision", "threads", "episodes", "episodes/s (med)",
              "CPU ms/episode", "cores used");
  for (const auto& v : out["visions"]) {
    for (const auto& j : v["runs"])
      std::printf(
          "%-10s %8d %9lld %16.1f %15.2f %11.2f\n", v["vision"].get<std::string>().c_str(),
          j["threads"].get<int>(), static_cast<long long>(v["episodes"].get<std::int64_t>()),
          j["median_episodes_per_s"].get<double>(), j["median_cpu_ms_per_episode"].get<double>(),
          j["median_cores_used"].get<double>());
    if (v.contains("ratio_2_over_1")) {
      std::printf("%-10s 2 threads / 1 thread: %.2fx (per repetition:",
                  v["vision"].get<std::string>().c_str(), v["ratio_2_over_1"].get<double>());
      for (double r : v["ratio_per_repetition"]) std::printf(" %.2f", r);
      std::printf(")\n");
    }
    std::printf("%-10s databases of every run identical: %s\n",
                v["vision"].get<std::string>().c_str(),
                v["databases_identical"].get<bool>() ? "yes" : "NO");
  }
  if (out.contains("rendered_over_projected")) {
    const auto& r = out["rendered_over_projected"];
    std::printf("rendered / projected, the same %lld episodes from empty:",
                static_cast<long long>(r["episodes"].get<std::int64_t>()));
    for (const auto& [t, x] : r["ratio"].items())
      std::printf(" %s thread%s %.2f %%", t.c_str(), t == "1" ? "" : "s", 100 * x.get<double>());
    std::printf("\n");
  }
  return status;
}
