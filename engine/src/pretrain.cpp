#include <calfree/engine/progress.hpp>
#include <calfree/engine/ranks.hpp>
#include <calfree/engine/runs.hpp>
#include <calfree/engine/sections.hpp>
#include <calfree/engine/shares.hpp>

#include "messages.hpp"

#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <opencv2/core.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <numeric>
#include <set>
#include <thread>
#include <tuple>
#include <vector>

// built with -fsanitize=thread (GCC defines the first, Clang has the second)
#if defined(__SANITIZE_THREAD__)
#define CALFREE_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define CALFREE_TSAN 1
#endif
#endif

namespace calfree::engine {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double sum = 0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

std::string database_path(const Setup& setup, const std::string& override_path) {
  return override_path.empty() ? setup.section<DatabaseSection>().path : override_path;
}

DatabaseFile open_database(const Setup& setup, const std::string& path) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  DatabaseFile f = DatabaseFile::open(path, setup.rig().grid, setup.fingerprint());
  if (f.migrated_from())
    spdlog::warn(
        "{}: database schema version {} migrated to {} (its cells answer with their mean "
        "until new samples bring image offsets)",
        path, f.migrated_from(), f.schema_version());
  return f;
}

Database load_database(const Setup& setup, const DatabaseFile& file) {
  Database db = file.load();
  db.set_answer_options(setup.section<DatabaseSection>().answer);
  return db;
}

Database read_database(const Setup& setup, const std::string& path) {
  DatabaseFile f = DatabaseFile::open_existing(path);
  if (f.grid().rows != setup.rig().grid.rows || f.grid().cols != setup.rig().grid.cols ||
      f.fingerprint() != setup.fingerprint())
    open_database(setup, path);  // raises the precise refusal before anything is written
  if (f.schema_version() < kDatabaseSchemaVersion)
    spdlog::warn(
        "{}: database schema version {}, read as it is (its cells answer with their "
        "mean); `calfree db migrate {}` converts it",
        path, f.schema_version(), path);
  return load_database(setup, f);
}

namespace {

// tbb::parallel_for(first, last, body) in the arena. Under ThreadSanitizer plain threads take
// the place of TBB's workers, as many as the arena has: libtbb is not instrumented, so TSan sees
// none of the synchronisation inside it and reports every hand-over of a task as a race. The
// bodies, the thread count and the sessions per thread stay the same (docs/sanitizers.md).
template <class Body>
void run_parallel(tbb::task_arena& arena, std::int64_t first, std::int64_t last, const Body& body) {
#ifdef CALFREE_TSAN
  std::atomic<std::int64_t> next{first};
  std::mutex m;
  std::exception_ptr error;
  auto work = [&] {
    try {
      for (std::int64_t i = next++; i < last; i = next++) body(i);
    } catch (...) {
      const std::lock_guard lock(m);
      if (!error) error = std::current_exception();
      next = last;
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < arena.max_concurrency(); ++t) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  if (error) std::rethrow_exception(error);
#else
  arena.execute([&] { tbb::parallel_for(first, last, body); });
#endif
}

// A plugin put in place of the one a config section names, with its adapted parameters.
struct Override {
  const PluginInfo* plugin = nullptr;
  Params params;
};

// One Session per worker thread, made on first use in that thread, with the vision and learner
// replaced where an override is given (pretrain.vision; compare's methods).
class SessionPool {
 public:
  SessionPool(const Setup& setup, Override vision, Override learner = {})
      : setup_(setup), vision_(std::move(vision)), learner_(std::move(learner)) {}
  Session& local() {
    auto& slot = sessions_.local();
    if (!slot) {
      slot = std::make_unique<Session>(setup_.make_session());
      if (vision_.plugin) {
        slot->vision.reset();
        slot->vision = setup_.plugins().make_vision(*vision_.plugin, vision_.params,
                                                    VisionContext{setup_.rig(), *slot->robot});
      }
      if (learner_.plugin)
        slot->learner = setup_.plugins().make_learner(*learner_.plugin, learner_.params);
      // a session is the robot's model and the plugins (about 150 ms for the Bullet PA-10): one
      // per worker thread, made once; --log-level trace counts them (the MPI test reads it)
      spdlog::trace("a session made for a worker thread");
    }
    return *slot;
  }
  // truth_source() of the sessions made so far ("" before any).
  std::string truth() const {
    for (const auto& slot : sessions_)
      if (slot) return truth_source(*slot);
    return "";
  }

 private:
  const Setup& setup_;
  Override vision_, learner_;
  tbb::enumerable_thread_specific<std::unique_ptr<Session>> sessions_;
};

// pretrain.vision, when it names another plugin than the vision section.
Override pretrain_vision(const Setup& setup) {
  const std::string& name = setup.section<PretrainSection>().vision;
  if (name.empty() || name == setup.plugin("vision").name) return {};
  const PluginInfo& plugin =
      setup.plugins().require(PluginKind::Vision, name, setup.params("pretrain").where("vision"));
  return {&plugin, adapt_params(setup, "vision", plugin)};
}

std::int64_t meta_int(const DatabaseFile& f, const std::string& key, std::int64_t fallback) {
  const auto v = f.meta(key);
  if (!v) return fallback;
  try {
    return std::stoll(*v);
  } catch (const std::exception&) {
    throw DatabaseRefused(DatabaseRefused::Reason::Damaged,
                          f.path() + ": meta value " + key + " = '" + *v + "' is not a number");
  }
}

// The learner section's value of a key the engine reads by name (learner.hpp: stop_J, J_unit_px,
// stop_ball, to report the end condition), NaN where the learner has none.
double learner_number(const Setup& setup, const std::string& key) {
  const Params& learner = setup.params("learner");
  return learner.has(key) ? learner.number(key) : std::numeric_limits<double>::quiet_NaN();
}

int resolve_threads(const Setup& setup, const std::optional<int>& threads) {
  int t = threads ? *threads : setup.section<PretrainSection>().threads;
  if (t <= 0) t = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return t;
}

}  // namespace

namespace {

// What every rank must know of the run before its first batch; rank 0 reads it from the file.
struct RunPlan {
  std::uint64_t seed = 0;
  // the run: episodes [done_before, target), batches aligned to run_start
  std::int64_t done_before = 0, target = 0, run_start = 0;
};

// The run the file records (--resume) or a new one, recorded in the file.
RunPlan plan_run(const Setup& setup, const PretrainOptions& options, DatabaseFile& file) {
  const auto& p = setup.section<PretrainSection>();
  const std::string& path = file.path();
  RunPlan plan;
  plan.done_before = meta_int(file, "episodes_done", 0);
  plan.seed = options.seed ? *options.seed : p.seed;
  if (options.resume) {
    if (!file.meta("episodes_target"))
      throw ConfigError(path + ": --resume: the database records no pretraining run");
    const auto stored_seed = static_cast<std::uint64_t>(meta_int(file, "run_seed", 0));
    if (options.seed && *options.seed != stored_seed)
      throw ConfigError(path + ": --resume: the run used seed " + std::to_string(stored_seed) +
                        ", not " + std::to_string(*options.seed));
    plan.seed = stored_seed;
    plan.target = meta_int(file, "episodes_target", 0);
    if (options.episodes && *options.episodes != plan.target - meta_int(file, "run_start", 0))
      throw ConfigError(path + ": --resume: the run was for " +
                        std::to_string(plan.target - meta_int(file, "run_start", 0)) +
                        " episodes, not " + std::to_string(*options.episodes));
  } else {
    // a new run, continuing the episode numbering of whatever the file holds
    plan.target = plan.done_before + (options.episodes ? *options.episodes : p.episodes);
    file.commit_cells({}, {{"run_seed", std::to_string(plan.seed)},
                           {"run_start", std::to_string(plan.done_before)},
                           {"episodes_target", std::to_string(plan.target)},
                           {"episodes_done", std::to_string(plan.done_before)}});
  }
  plan.run_start = meta_int(file, "run_start", 0);
  return plan;
}

// One merged episode in the run's and its batch's counts.
void count_episode(const EpisodeRun& r, PretrainSummary& sum, BatchStats& b, double& moves) {
  moves += r.result.moves;
  sum.db_moves += r.result.db_moves;
  sum.db_moves_limited += r.result.db_moves_limited;
  if (r.result.pattern != Pattern::Miss) {
    auto& m = sum.pattern_moves[static_cast<std::size_t>(r.result.pattern)];
    m.first += r.result.moves;
    ++m.second;
    if (r.result.success) ++sum.pattern_converged[static_cast<std::size_t>(r.result.pattern)];
  }
  if (r.failed) ++b.failed;
  if (r.result.success) ++b.success;
  switch (r.result.pattern) {
    case Pattern::Hit:
      ++b.hit;
      break;
    case Pattern::Neighbour:
      ++b.neighbour;
      break;
    case Pattern::Cold:
      ++b.cold;
      break;
    case Pattern::Miss:
      ++b.miss;
      break;
  }
}

// Cells as rank 0 sends them (a count, then key and cell each), and as the others take them in.
void write_cells(wire::Writer& w, const std::vector<std::pair<Key, Cell>>& cells) {
  w.pod(static_cast<std::uint64_t>(cells.size()));
  for (const auto& [k, c] : cells) messages::put(w, k), messages::put(w, c);
}

void read_cells(wire::Reader& in, Database& db) {
  for (auto n = in.pod<std::uint64_t>(); n > 0; --n) {
    const Key k = messages::get_key(in);
    db.put(k, messages::get_cell(in));
  }
  in.expect_end();
}

// What a rank says to rank 0 while a batch runs (the first byte of its message).
enum class Say : std::uint8_t {
  Ask = 1,     // the next share, for a rank of `threads` workers
  Results = 2  // the episodes of a share, with their indices
};

// Runs the batch's episodes [first, first + n) on every rank and brings them to rank 0.
// Rank 0 hands them out as the ranks ask: a rank asks for its next share while it runs the
// current one, and the shares shrink as the batch empties (guided scheduling), so a rank that
// drew cheap episodes takes more and the batch ends with its dearest episode, not with the
// dearest fixed share; rank 0's own workers take one episode at a time from the same counter.
// Which rank runs an episode changes nothing in it (seed and database are the batch's).
// Every other rank's first share is known to all without a message (first_share()), so no rank
// waits for rank 0's answer at the batch's start.
// Rank 0's workers first run `lead_first` (the previous batch's commit), while the others start.
// At rank 0 `runs` holds every episode in order (the others' without traces) and `own` marks
// its own; every rank gets `mine`, what it ran, with the indices. An error is raised only once
// the hand-out is complete (the shares given after it come back empty), so no rank is left
// waiting; the caller agrees on it (Ranks::agree).
struct BatchRuns {
  std::vector<EpisodeRun> runs;  // rank 0
  std::vector<char> own;         // rank 0: 1 where it ran the episode itself
  std::vector<std::pair<std::int64_t, EpisodeRun>> mine;  // the other ranks
};

void run_batch(Ranks& ranks, tbb::task_arena& arena, std::int64_t first, std::int64_t n,
               const std::function<EpisodeRun(std::int64_t)>& episode,
               const std::function<void()>& lead_first, BatchRuns& out) {
  const int threads = arena.max_concurrency(), size = ranks.size();
  if (ranks.lead()) {
    out.runs.assign(static_cast<std::size_t>(n), {});
    out.own.assign(static_cast<std::size_t>(n), 0);
    std::atomic<std::int64_t> next{size > 1 ? first_share(size, size, n).first : 0};
    std::atomic<bool> computed{false};      // rank 0's workers have no more to do
    std::atomic<std::int64_t> own_done{0};  // rank 0's episodes of the batch so far
    const auto started = std::chrono::steady_clock::now();
    std::exception_ptr local_error, serve_error;
    auto compute = [&] {
      try {
        lead_first();
        // one task per episode, each taking the next one left: as many tasks as the scheduler
        // can spread over the workers (a task per worker could leave one doing them all)
        run_parallel(arena, 0, n, [&](std::int64_t) {
          const std::int64_t k = next++;
          if (k >= n) return;  // taken by another rank
          out.runs[static_cast<std::size_t>(k)] = episode(first + k);
          out.own[static_cast<std::size_t>(k)] = 1;
          ++own_done;
        });
      } catch (...) {
        local_error = std::current_exception();
        next = n;
      }
      computed = true;
    };
    if (size == 1) {
      compute();
    } else {
      // the episodes run here, on the thread whose session was made before the run (a thread
      // of their own would make another, about 150 ms of the first batch); a thread of its own
      // talks to MPI meanwhile (serialized: this one makes no MPI call until it is joined)
      std::thread hand_out([&] {
        try {
          // until every other rank has been told "no more" and has sent back all it was given
          std::vector<int> given(static_cast<std::size_t>(size), 0);
          std::vector<std::int64_t> latest(static_cast<std::size_t>(size), 0);  // share counts
          for (int r = 1; r < size; ++r) {
            latest[static_cast<std::size_t>(r)] = first_share(r, size, n).second;
            given[static_cast<std::size_t>(r)] = latest[static_cast<std::size_t>(r)] > 0 ? 1 : 0;
          }
          std::vector<char> closed(static_cast<std::size_t>(size), 0);
          std::vector<std::int64_t> waiting(static_cast<std::size_t>(size), 0);  // held asks
          int open = size - 1;
          // workers per rank, as their asks tell (rank 0's count until a rank has asked)
          std::vector<std::int64_t> workers(static_cast<std::size_t>(size), threads);
          auto answer = [&](std::size_t to, std::int64_t their_threads, bool in_hand) {
            workers[to] = their_threads;
            const std::int64_t left = std::max<std::int64_t>(0, n - next.load());
            // an ask with a share in hand: the one given last, which the rank has just started
            const std::int64_t share =
                next_share(left, in_hand ? latest[to] : 0, their_threads,
                           std::accumulate(workers.begin(), workers.end(), std::int64_t{0}), size);
            const std::int64_t k = next.fetch_add(share);
            const std::int64_t count = k < n ? std::min(share, n - k) : 0;
            wire::Writer reply;
            reply.pod(k);
            reply.pod(count);
            ranks.send(static_cast<int>(to), std::move(reply.bytes()));
            latest[to] = count;
            if (count > 0)
              ++given[to];
            else
              closed[to] = 1;
          };
          // The longest nap between probes that answers every rank before it needs the answer:
          // a rank asks for its next share as it starts the one it was given last, so that one's
          // duration (its episodes x rank 0's wall time per own episode so far, the commit at
          // the batch's start included) bounds the wait, a quarter of it with margin. Every wake-up
          // takes a core from a worker: at a fixed 250 us the episodes ran 2 % slower than with 1
          // to 2 ms naps. A held ask, and rank 0's workers done, wait for results that end the
          // batch: 50 us.
          auto longest_nap_us = [&]() -> int {
            const bool held = std::any_of(waiting.begin(), waiting.end(), [](auto t) { return t; });
            const std::int64_t done = own_done.load();
            if (computed || held || done == 0) return 50;
            std::int64_t fewest = n;
            for (int r = 1; r < size; ++r)
              if (!closed[static_cast<std::size_t>(r)])
                fewest = std::min(fewest, latest[static_cast<std::size_t>(r)]);
            const double mean_us = std::chrono::duration<double, std::micro>(
                                       std::chrono::steady_clock::now() - started)
                                       .count() /
                                   static_cast<double>(done);
            return static_cast<int>(
                std::clamp(static_cast<double>(fewest) * mean_us / 4, 50.0, 2000.0));
          };
          while (open > 0) {
            auto message = ranks.receive(5000, longest_nap_us());
            if (!message) continue;
            const auto from = static_cast<std::size_t>(message->first);
            wire::Reader in(message->second);
            if (in.pod<Say>() == Say::Ask) {
              const auto their_threads = std::max<std::int64_t>(1, in.pod<int>());
              const bool in_hand = in.pod<bool>();
              if (in_hand && hold_ask(n - next.load(), their_threads, size))
                waiting[from] = their_threads;
              else
                answer(from, their_threads, in_hand);
            } else {
              --given[from];
              try {
                for (auto c = in.pod<std::uint32_t>(); c > 0; --c) {
                  const auto k = in.pod<std::int64_t>();
                  if (k < 0 || k >= n)
                    throw std::runtime_error("a rank sent an episode not of its batch");
                  out.runs[static_cast<std::size_t>(k)] = messages::get_run(in);
                }
                in.expect_end();
              } catch (...) {
                // the hand-out goes on to its end (no more shares), so no rank is left waiting
                if (!serve_error) serve_error = std::current_exception();
                next = n;
              }
              if (waiting[from]) answer(from, std::exchange(waiting[from], 0), false);
            }
            if (closed[from] == 1 && given[from] == 0) closed[from] = 2, --open;
          }
        } catch (...) {
          if (!serve_error) serve_error = std::current_exception();
          next = n;
        }
      });
      compute();
      hand_out.join();
      if (serve_error) std::rethrow_exception(serve_error);
    }
    if (local_error) std::rethrow_exception(local_error);
    return;
  }
  auto ask = [&](bool in_hand) {
    wire::Writer w;
    w.pod(Say::Ask);
    w.pod(threads);
    w.pod(in_hand);
    ranks.send(0, std::move(w.bytes()));
  };
  auto answer = [&] {
    for (;;)  // this rank's workers are idle meanwhile: short naps
      if (auto m = ranks.receive(1000, 50)) {
        wire::Reader in(m->second);
        const auto k = in.pod<std::int64_t>();
        return std::pair{k, in.pod<std::int64_t>()};
      }
  };
  std::exception_ptr error;
  auto [k, count] = first_share(ranks.rank(), size, n);
  if (count == 0) ask(false), std::tie(k, count) = answer();
  for (; count > 0; std::tie(k, count) = answer()) {
    ask(true);  // the next share while this one runs
    std::vector<EpisodeRun> part(static_cast<std::size_t>(count));
    if (!error) {
      try {
        run_parallel(arena, 0, count, [&](std::int64_t j) {
          part[static_cast<std::size_t>(j)] = episode(first + k + j);
        });
      } catch (...) {
        error = std::current_exception();  // the rest of the batch comes back empty
      }
    }
    wire::Writer w;
    w.pod(Say::Results);
    w.pod(static_cast<std::uint32_t>(count));
    for (std::int64_t j = 0; j < count; ++j) {
      w.pod(k + j);
      messages::put(w, part[static_cast<std::size_t>(j)], false);
    }
    ranks.send(0, std::move(w.bytes()));
    for (std::int64_t j = 0; j < count; ++j)
      out.mine.emplace_back(first + k + j, std::move(part[static_cast<std::size_t>(j)]));
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace

PretrainSummary pretrain(const Setup& setup, const PretrainOptions& options,
                         const std::atomic<bool>& stop) {
  const std::string path = database_path(setup, options.db_path);
  std::unique_ptr<Ranks> alone;
  Ranks& ranks = options.ranks ? *options.ranks : *(alone = single_process());
  const bool lead = ranks.lead();
  const int n_ranks = ranks.size();

  SessionPool pool(setup, pretrain_vision(setup));
  std::optional<DatabaseFile> file;  // rank 0's alone
  Database db(setup.rig().grid);
  RunPlan plan;
  ranks.agree([&] {
    // refused before open_database() would create the file: a refusal leaves nothing behind
    if (lead && options.resume && !std::filesystem::exists(path))
      throw ConfigError(path + ": --resume: no such database file");
    // every plugin is made (this thread's session) on every rank before the file is created or
    // written: a plugin that fails to load or construct leaves no database and no run record
    pool.local();
  });
  ranks.agree([&] {
    if (!lead) return;
    file.emplace(open_database(setup, path));
    db = load_database(setup, *file);
    plan = plan_run(setup, options, *file);
  });
  const std::int64_t batch = setup.section<PretrainSection>().batch;

  PretrainSummary sum;
  sum.threads = resolve_threads(setup, options.threads);
  sum.ranks = n_ranks;
  {
    // for Fig. 11, in the learner's units where it states them (a plugin learner may not)
    if (const double unit = learner_number(setup, "J_unit_px"); !std::isnan(unit))
      sum.J_unit_px = unit;
    const double stop_J = learner_number(setup, "stop_J"),
                 stop_ball = learner_number(setup, "stop_ball");
    if (!std::isnan(stop_J) && (std::isnan(stop_ball) || stop_ball == 0)) sum.stop_J = stop_J;
  }
  cv::setNumThreads(1);  // OpenCV's own pool would fight TBB's workers
  tbb::task_arena arena(sum.threads);
  std::int64_t done = 0;
  bool more = false;  // rank 0's verdict: another batch
  auto decide = [&] { more = done < plan.target && !stop.load() && sum.fault.empty(); };
  if (lead) done = plan.done_before, decide();
  // the run and the database as rank 0 read them, to every rank
  if (n_ranks > 1) {
    wire::Writer w;
    if (lead) {
      w.pod(plan);
      w.pod(more);
      write_cells(w, db.sorted());
    }
    ranks.broadcast(w.bytes());
    ranks.agree([&] {
      if (lead) return;
      wire::Reader in(w.bytes());
      plan = in.pod<RunPlan>();
      more = in.pod<bool>();
      read_cells(in, db);
      db.set_answer_options(setup.section<DatabaseSection>().answer);
      done = plan.done_before;
    });
  }
  sum.target = plan.target;
  Progress progress("pretrain", plan.target - plan.done_before, options.quiet || !lead);
  // this rank's last successful episode of each pattern (hit, neighbour, cold) among the merged
  // ones, by episode index, for the report
  std::array<std::pair<std::int64_t, std::optional<EpisodeRun>>, 3> examples;

  // The batch merged last, committed by rank 0's workers while the next batch starts (the other
  // ranks take more of its episodes meanwhile), and after the last batch.
  struct Commit {
    std::vector<std::pair<Key, Cell>> cells;
    std::int64_t done = 0, number = 0;
  };
  std::optional<Commit> pending;
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  std::atomic<std::int64_t> episode_ns{0};  // this rank's workers, summed
  auto commit = [&] {
    if (!pending) return;
    file->commit_cells(pending->cells, {{"episodes_done", std::to_string(pending->done)}});
    // the batch is on disk now; --log-level debug shows it (the crash-safety test reads it):
    // K counts batches from the run's start, E = episodes_done as stored, C = cells stored
    spdlog::debug("committed batch {} episodes {} cells {}", pending->number, pending->done,
                  db.size());
    pending.reset();
  };
  while (more) {
    // batches are aligned to the start of the run, whatever the interruptions
    const std::int64_t first = done;
    const std::int64_t end =
        std::min(plan.target, plan.run_start + ((first - plan.run_start) / batch + 1) * batch);
    const std::int64_t n = end - first;
    BatchRuns batch_runs;
    const auto batch_start = Clock::now();
    ranks.agree([&] {
      run_batch(
          ranks, arena, first, n,
          [&](std::int64_t index) {
            const auto t0 = Clock::now();
            Rng rng(episode_seed(plan.seed, static_cast<std::uint64_t>(index)));
            EpisodeRun run = run_episode(setup, pool.local(), db, rng, drawn_target(setup, rng));
            episode_ns +=
                std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
            return run;
          },
          commit, batch_runs);
    });
    const auto batch_end = Clock::now();
    sum.batches_s += seconds(batch_end - batch_start);
    const std::vector<EpisodeRun>& runs = batch_runs.runs;
    wire::Writer next;  // what the next batch reads, from rank 0
    ranks.agree([&] {
      if (!lead) return;
      // merge in episode order
      std::set<Key> touched;
      BatchStats b;
      double moves = 0;
      std::int64_t merged_end = end;
      ++sum.batches;
      for (std::size_t k = 0; k < runs.size(); ++k) {
        const EpisodeRun& r = runs[k];
        const std::int64_t index = first + static_cast<std::int64_t>(k);
        if (!batch_runs.own[k]) ++sum.remote_episodes;
        if (!r.robot_fault.empty()) {
          // a faulted robot sends nothing more: keep what came before, record where it stopped
          sum.fault = r.robot_fault;
          merged_end = index;
          break;
        }
        for (const auto& sample : r.result.samples) {
          db.add(sample, index);
          touched.insert(sample.key);
        }
        count_episode(r, sum, b, moves);
      }
      std::vector<std::pair<Key, Cell>> cells;
      for (const Key& k : touched) cells.emplace_back(k, *db.find(k));
      const std::int64_t merged = merged_end - first;
      done = merged_end;
      b.end = done;
      b.mean_moves = merged > 0 ? moves / static_cast<double>(merged) : 0;
      b.cells = static_cast<std::int64_t>(db.size());
      sum.hit += b.hit;
      sum.neighbour += b.neighbour;
      sum.cold += b.cold;
      sum.miss += b.miss;
      sum.failed += b.failed;
      sum.converged += b.success;
      sum.curve.push_back(b);
      const double e = static_cast<double>(std::max<std::int64_t>(1, done - plan.done_before));
      progress.update(done - plan.done_before,
                      "cells " + std::to_string(db.size()) + ", hit " +
                          std::to_string(static_cast<int>(100 * sum.hit / e)) + "% nbr " +
                          std::to_string(static_cast<int>(100 * sum.neighbour / e)) + "% cold " +
                          std::to_string(static_cast<int>(100 * sum.cold / e)) + "%");
      decide();
      if (n_ranks > 1) {
        next.pod(done);
        next.pod(more);
        write_cells(next, cells);
      }
      pending = Commit{std::move(cells), merged_end, (first - plan.run_start) / batch + 1};
    });
    if (n_ranks > 1) {
      ranks.broadcast(next.bytes());
      ranks.agree([&] {
        if (lead) return;
        wire::Reader in(next.bytes());
        done = in.pod<std::int64_t>();
        more = in.pod<bool>();
        read_cells(in, db);
      });
    }
    // this rank's successful episodes among the merged ones
    auto keep = [&](std::int64_t index, EpisodeRun& run) {
      const auto slot = static_cast<std::size_t>(run.result.pattern);
      if (index < done && slot < 3 && run.result.success) examples[slot] = {index, std::move(run)};
    };
    for (std::size_t k = 0; k < batch_runs.own.size(); ++k)
      if (batch_runs.own[k]) keep(first + static_cast<std::int64_t>(k), batch_runs.runs[k]);
    for (auto& [index, run] : batch_runs.mine) keep(index, run);
    sum.between_s += seconds(Clock::now() - batch_end);
  }
  ranks.agree([&] {
    if (lead) commit();
  });
  progress.finish();
  sum.bytes_to_lead = ranks.bytes_to_lead();
  sum.bytes_from_lead = ranks.bytes_from_lead();
  sum.episode_s = 1e-9 * static_cast<double>(episode_ns.load());
  // the examples at rank 0: the latest of each pattern over every rank, and their episode time
  if (n_ranks > 1) {
    wire::Writer w;
    w.pod(sum.episode_s);
    for (const auto& [index, run] : examples) {
      w.pod(run ? index : std::int64_t{-1});
      if (run) messages::put(w, *run, true);
    }
    const auto all = ranks.gather(w.bytes());
    for (std::size_t r = 1; r < all.size(); ++r) {
      wire::Reader in(all[r]);
      sum.episode_s += in.pod<double>();
      for (auto& [index, run] : examples) {
        const auto theirs = in.pod<std::int64_t>();
        if (theirs < 0) continue;
        EpisodeRun got = messages::get_run(in);
        if (!run || theirs > index) index = theirs, run = std::move(got);
      }
    }
  }
  sum.episodes = done - plan.done_before;
  sum.done = done;
  sum.cells = static_cast<std::int64_t>(db.size());
  sum.wall_s = progress.elapsed_s();
  sum.episodes_per_s = sum.wall_s > 0 ? static_cast<double>(sum.episodes) / sum.wall_s : 0;
  sum.interrupted = done < plan.target;
  for (auto& [index, run] : examples)
    if (run) sum.examples.push_back(std::move(*run));
  return sum;
}

namespace {

// The held-out targets of eval and compare: target i is drawn from episode_seed(seed ^ kHeldOut,
// i), a stream of its own, so the same seed number never draws pretraining's targets. Runs the
// n episodes in chunks (so the progress line moves, `done(k)` after the first k) and returns
// them in target order.
std::vector<EpisodeRun> run_held_out(const Setup& setup, tbb::task_arena& arena, SessionPool& pool,
                                     const Database& db, std::int64_t n, std::uint64_t seed,
                                     const std::function<void(std::int64_t)>& done,
                                     std::optional<int> reach_moves = std::nullopt) {
  constexpr std::uint64_t kHeldOut = 0x68656c646f7574ULL;  // "heldout"
  std::vector<EpisodeRun> runs(static_cast<std::size_t>(n));
  const std::int64_t chunk = 20;
  for (std::int64_t first = 0; first < n; first += chunk) {
    run_parallel(arena, first, std::min(n, first + chunk), [&](std::int64_t i) {
      Rng rng(episode_seed(seed ^ kHeldOut, static_cast<std::uint64_t>(i)));
      runs[static_cast<std::size_t>(i)] =
          run_episode(setup, pool.local(), db, rng, drawn_target(setup, rng), reach_moves);
    });
    done(std::min(n, first + chunk));
  }
  return runs;
}

}  // namespace

namespace {
// Where eval's `key` of the end condition came from: "learner.stop_J (FILE:LINE:COL)", "... (the
// default of learner plugin 'X')", or "learner plugin 'X' has no stop_J".
std::string eval_source(const Setup& setup, const std::string& key) {
  const Params& learner = setup.params("learner");
  const std::string plugin = "learner plugin '" + setup.plugin("learner").name + "'";
  if (!learner.has(key)) return plugin + " has no " + key;
  const std::string where = learner.where(key);
  if (where != "default") return "learner." + key + " (" + where + ")";
  return "learner." + key + " (the default of " + plugin + ")";
}
}  // namespace

EvalSummary evaluate(const Setup& setup, const Database& db, const EvalOptions& options) {
  const auto& eval = setup.section<EvalSection>();
  const std::int64_t n = options.targets ? *options.targets : eval.targets;
  const std::uint64_t seed = options.seed ? *options.seed : eval.seed;

  cv::setNumThreads(1);
  tbb::task_arena arena(resolve_threads(setup, options.threads));
  // the configured learner reaches from the database alone (its DatabaseReacher: its search
  // window and end condition), eval.max_moves database moves per target
  SessionPool pool(setup, {});
  database_reacher(setup, pool.local(), "eval");  // before any episode: one line if it has none
  Progress progress("eval", n, options.quiet);
  const std::vector<EpisodeRun> runs = run_held_out(
      setup, arena, pool, db, n, seed, [&](std::int64_t k) { progress.update(k); },
      static_cast<int>(eval.max_moves));
  progress.finish();

  EvalSummary s;
  s.n = n;
  s.truth = pool.truth();
  s.stop_J = learner_number(setup, "stop_J");
  s.stop_ball = learner_number(setup, "stop_ball");
  s.stop_J_from = eval_source(setup, "stop_J");
  s.stop_ball_from = eval_source(setup, "stop_ball");
  const auto& box = setup.section<TargetsSection>();
  const Vec3 mid = 0.5 * (box.min_mm + box.max_mm);
  std::map<std::string, EvalRegion> regions;
  // the first database move's J and tip error, and the final ones (where known)
  std::vector<double> first_Js, first_errors, final_Js, final_errors;
  double sum_moves = 0;
  std::int64_t first_ok = 0, final_ok = 0, limited = 0, hits = 0, hits_ok = 0;
  for (const EpisodeRun& run : runs) {
    const EpisodeResult& r = run.result;
    const Vec3 target = run.target.value_or(Vec3::Zero());
    const FirstMove& f = r.first_move;
    if (f.success) ++first_ok;
    if (r.pattern == Pattern::Hit) ++hits, hits_ok += f.success ? 1 : 0;
    if (f.limited) ++limited;
    if (std::isfinite(f.J)) first_Js.push_back(f.J);
    if (std::isfinite(f.tip_error_mm)) first_errors.push_back(f.tip_error_mm);
    if (r.success) ++final_ok;
    if (std::isfinite(r.final_J)) final_Js.push_back(r.final_J);
    if (std::isfinite(r.tip_error_mm)) final_errors.push_back(r.tip_error_mm);
    const std::string name = std::string(target.x() < mid.x() ? "near" : "far") + "-" +
                             (target.y() < mid.y() ? "right" : "left") + "-" +
                             (target.z() < mid.z() ? "low" : "high");
    EvalRegion& g = regions[name];
    g.name = name;
    ++g.n;
    if (run.failed) ++s.failed;
    if (r.pattern == Pattern::Hit)
      ++s.hit_rate, ++g.hit_rate;
    else if (r.pattern == Pattern::Neighbour)
      ++s.neighbour_rate, ++g.neighbour_rate;
    else
      ++s.miss_rate, ++g.miss_rate;
    if (std::isfinite(f.tip_error_mm)) g.mean_tip_error_mm += f.tip_error_mm;
    sum_moves += r.moves;
  }
  const double dn = static_cast<double>(std::max<std::int64_t>(1, n));
  s.hit_rate /= dn;
  s.neighbour_rate /= dn;
  s.miss_rate /= dn;
  s.mean_moves = sum_moves / dn;
  s.first_move.success_rate = static_cast<double>(first_ok) / dn;
  s.first_move.mean_J = mean_of(first_Js);
  s.first_move.mean_tip_error_mm = mean_of(first_errors);
  s.first_move.p95_tip_error_mm = percentile(first_errors, 0.95);
  s.first_move.clamped_rate = static_cast<double>(limited) / dn;
  s.first_move.hit_success_rate =
      hits ? static_cast<double>(hits_ok) / static_cast<double>(hits) : std::nan("");
  s.final.success_rate = static_cast<double>(final_ok) / dn;
  s.final.mean_moves = s.mean_moves;
  s.final.mean_J = mean_of(final_Js);
  s.final.mean_tip_error_mm = mean_of(final_errors);
  s.final.p95_tip_error_mm = percentile(final_errors, 0.95);
  // the top-level figures are the first move's (the paper's single database move)
  s.mean_final_J = s.first_move.mean_J;
  s.mean_tip_error_mm = s.first_move.mean_tip_error_mm;
  s.p95_tip_error_mm = s.first_move.p95_tip_error_mm;
  for (auto& [name, g] : regions) {
    const double gn = static_cast<double>(g.n);
    g.mean_tip_error_mm /= gn;
    g.hit_rate /= gn;
    g.neighbour_rate /= gn;
    g.miss_rate /= gn;
    s.regions.push_back(g);
  }
  return s;
}

const std::vector<std::string>& compare_methods() {
  static const std::vector<std::string> names = {"spsa_paper",     "spsa",      "neighbour_spsa",
                                                 "database_mean",  "database",  "broyden",
                                                 "broyden_seeded", "calibrated"};
  return names;
}

std::vector<CompareMethod> compare(const Setup& setup, const Database& db,
                                   const CompareOptions& options) {
  const auto& eval = setup.section<EvalSection>();
  const std::int64_t n = options.targets ? *options.targets : eval.targets;
  const std::uint64_t seed = options.seed ? *options.seed : eval.seed;
  const std::vector<std::string> names =
      options.methods.empty() ? compare_methods() : options.methods;
  for (const auto& name : names)
    if (std::find(compare_methods().begin(), compare_methods().end(), name) ==
        compare_methods().end())
      throw ConfigError("compare: unknown method '" + name +
                        "' (known: " + fmt::format("{}", fmt::join(compare_methods(), ", ")) + ")");
  Database mean_db = db;  // database_mean: the paper's cell means
  AnswerOptions mean_answers = db.answer_options();
  mean_answers.mode = AnswerOptions::Mode::Mean;
  mean_db.set_answer_options(mean_answers);

  cv::setNumThreads(1);
  tbb::task_arena arena(resolve_threads(setup, options.threads));
  Progress progress("compare", n * static_cast<std::int64_t>(names.size()), options.quiet);
  std::vector<CompareMethod> out;
  for (const std::string& name : names) {
    const std::string plugin_name = name == "spsa_paper" ? "spsa"
                                    : name == "database" || name == "database_mean"
                                        ? "database_only"
                                    : name == "broyden_seeded" ? "broyden"
                                                               : name;
    const PluginInfo& plugin = setup.plugins().require(PluginKind::Learner, plugin_name, "compare");
    Params learner = adapt_params(setup, "learner", plugin);
    auto set = [&](const std::string& key, ParamValue v) {
      learner.set(key, Params::Entry{std::move(v), "compare: " + name, ""});
    };
    if (name == "spsa_paper") set("spsa.c_mm", 30.0), set("spsa.alpha", 2.0);
    if (name == "database")
      set("db_corrections", ParamValue{static_cast<std::int64_t>(eval.max_moves) - 1});
    if (name == "database_mean") set("db_corrections", ParamValue{std::int64_t{0}});
    if (name == "broyden") set("broyden.init", std::string("probe"));
    if (name == "broyden_seeded") set("broyden.init", std::string("database"));
    const Database& use = name == "database_mean" ? mean_db : db;

    SessionPool pool(setup, {}, {&plugin, learner});
    const auto t0 = std::chrono::steady_clock::now();
    // eval's held-out targets: target i is the same for every method
    const std::int64_t before = static_cast<std::int64_t>(out.size()) * n;
    const std::vector<EpisodeRun> runs = run_held_out(
        setup, arena, pool, use, n, seed, [&](std::int64_t k) { progress.update(before + k); });
    CompareMethod m;
    m.name = name;
    m.n = n;
    m.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> moves, observations, first_errors, final_errors;
    std::size_t longest = 0;
    for (const EpisodeRun& r : runs) longest = std::max(longest, r.trace.size());
    m.mean_J_by_move.assign(longest, 0);
    m.reached_by_move.assign(longest, 0);
    std::vector<int> J_count(longest, 0);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const EpisodeRun& r = runs[i];
      if (r.result.success)
        ++m.success_rate;
      else
        spdlog::debug("compare: {} did not reach target {}: {}", name, i, r.result.message);
      moves.push_back(r.result.moves);
      observations.push_back(r.result.observations);
      if (std::isfinite(r.result.tip_error_mm)) final_errors.push_back(r.result.tip_error_mm);
      // the tip after the first move (the trace's second step), against the placed ball
      if (r.target && r.trace.size() > 1)
        first_errors.push_back((r.trace[1].tip_mm - *r.target).norm());
      double J = std::nan("");
      for (std::size_t k = 0; k < longest; ++k) {
        if (k < r.trace.size() && r.trace[k].complete) J = r.trace[k].J;
        if (std::isfinite(J)) m.mean_J_by_move[k] += J, ++J_count[k];
        if (r.result.success && static_cast<int>(k) >= r.result.moves) ++m.reached_by_move[k];
      }
    }
    const double dn = static_cast<double>(std::max<std::int64_t>(1, n));
    m.success_rate /= dn;
    for (std::size_t k = 0; k < longest; ++k) {
      m.mean_J_by_move[k] = J_count[k] ? m.mean_J_by_move[k] / J_count[k] : std::nan("");
      m.reached_by_move[k] /= dn;
    }
    m.median_moves = percentile(moves, 0.5);
    m.p95_moves = percentile(moves, 0.95);
    m.median_observations = percentile(observations, 0.5);
    m.mean_first_tip_error_mm = mean_of(first_errors);
    m.mean_final_tip_error_mm = mean_of(final_errors);
    out.push_back(std::move(m));
  }
  progress.finish();
  return out;
}

}  // namespace calfree::engine
