// Crash safety of pretraining (issue 8): `calfree pretrain` is killed with SIGKILL at random
// moments, many times: most kills a random delay after the run's first commit (so they land
// mid-run however fast or loaded the machine is), every fourth from the process start (so some
// land before the first commit or before the file exists); delays drawn from a fixed seed. After
// every kill the database file must open, pass SQLite's integrity check, and hold every batch the
// run reported committed (the `committed batch K episodes E cells C` lines of --log-level debug,
// printed after the commit returned); `--resume` then carries the run on. Each finished run must
// equal an uninterrupted run byte for byte (`calfree db export`).
//
// The real plugins (Bullet PA-10, projected cameras, neighbour_spsa, SQLite), small batches.
#include <support/process.hpp>

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <thread>

namespace {

namespace fs = std::filesystem;
using calfree::test::Child;
using calfree::test::Result;
using calfree::test::run_for;

const std::string kBin = CALFREE_BIN;
constexpr int kKills = 24;  // SIGKILLs in all
// per run: long enough that the run, not the program's start, takes most of its time (with
// database corrections an episode is a few moves: 1200 episodes take about 3 s on 2 cores)
constexpr int kEpisodes = 1200;
constexpr int kBatch = 40;
// any command that takes longer than this has hung (scaled for Debug and sanitizer builds:
// tests/CMakeLists.txt)
constexpr double kTimeout = 120 * CALFREE_TEST_TIME_SCALE;

// What the file says after a kill, read through the SQLite C API (not through calfree).
struct FileState {
  bool exists = false;
  std::string integrity;                // PRAGMA integrity_check: "ok" when sound
  std::optional<long long> done;        // meta episodes_done
  std::optional<long long> run_target;  // meta episodes_target: a run is recorded
  long long cells = -1;
};

FileState inspect(const std::string& path) {
  FileState s;
  s.exists = fs::exists(path);
  if (!s.exists) return s;
  sqlite3* db = nullptr;
  // read-only: the next `calfree pretrain --resume` finds the file as the kill left it
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    s.integrity = std::string("cannot open: ") + sqlite3_errmsg(db);
    sqlite3_close(db);
    return s;
  }
  auto query = [&](const char* sql, auto&& row) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) != SQLITE_OK) {
      s.integrity = std::string(sql) + ": " + sqlite3_errmsg(db);
      return;
    }
    while (sqlite3_step(st) == SQLITE_ROW) row(st);
    sqlite3_finalize(st);
  };
  std::string integrity;
  query("PRAGMA integrity_check", [&](sqlite3_stmt* st) {
    integrity += reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  });
  if (s.integrity.empty()) s.integrity = integrity;
  query("SELECT key, value FROM meta WHERE key IN ('episodes_done', 'episodes_target')",
        [&](sqlite3_stmt* st) {
          const std::string key = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
          const long long v = std::stoll(reinterpret_cast<const char*>(sqlite3_column_text(st, 1)));
          (key == "episodes_done" ? s.done : s.run_target) = v;
        });
  query("SELECT count(*) FROM cells",
        [&](sqlite3_stmt* st) { s.cells = sqlite3_column_int64(st, 0); });
  sqlite3_close(db);
  return s;
}

// The last `committed batch K episodes E cells C` line of a run's stderr.
struct Committed {
  int lines = 0;
  long long episodes = -1, cells = -1;
};

Committed last_committed(const std::string& err) {
  static const std::regex line(R"(committed batch (\d+) episodes (\d+) cells (\d+)\n)");
  Committed c;
  for (std::sregex_iterator it(err.begin(), err.end(), line), end; it != end; ++it) {
    ++c.lines;
    c.episodes = std::stoll((*it)[2]);
    c.cells = std::stoll((*it)[3]);
  }
  return c;
}

// Waits until `child` has written a `committed batch` line to stderr file `err`, or exited, or
// `timeout_s` passed. True when the line is there.
bool wait_for_first_commit(Child& child, const std::string& err, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (calfree::test::read_text(err).find("committed batch ") != std::string::npos) return true;
    if (!child.running()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

class CrashSafety : public calfree::test::TempDirTest {
 protected:
  std::string config() {
    return calfree::test::write_file(dir_ / "pa10.yaml", "include: " CALFREE_CONFIGS
                                                         "/sim.yaml\n"
                                                         "robot: {plugin: bullet_pa10}\n"
                                                         "vision: {plugin: projected}\n"
                                                         "pretrain: {vision: '', batch: " +
                                                             std::to_string(kBatch) +
                                                             ", seed: 11}\n");
  }
  std::vector<std::string> pretrain(const std::string& db, bool resume) {
    std::vector<std::string> argv = {kBin, "--log-level", "debug",       "pretrain", "-c", config(),
                                     "-t", "2",           "--no-report", "--db",     db};
    if (resume) {
      argv.push_back("--resume");
    } else {
      argv.push_back("-n");
      argv.push_back(std::to_string(kEpisodes));
    }
    return argv;
  }
  std::string export_csv(const std::string& db) {
    const Result r = run_for({kBin, "db", "export", db, "--csv"}, dir_, kTimeout);
    EXPECT_EQ(r.status, 0) << r.err;
    return r.out;
  }
};

TEST_F(CrashSafety, KilledPretrainingKeepsEveryReportedBatchAndResumesToTheSameDatabase) {
  const std::string reference_db = path("reference.db");
  // the uninterrupted run, timed from its start and from its first commit to its end
  Result full;
  double after_first_commit_s = 0;
  {
    const std::string tag = reference_db;
    const auto t0 = std::chrono::steady_clock::now();
    Child c(pretrain(reference_db, false), dir_, tag + ".out", tag + ".err");
    ASSERT_TRUE(wait_for_first_commit(c, tag + ".err", kTimeout)) << c.err();
    const auto t1 = std::chrono::steady_clock::now();
    const auto st = c.wait_for(kTimeout);
    ASSERT_TRUE(st) << "pretraining hung: " << c.err();
    const auto t2 = std::chrono::steady_clock::now();
    full.status = *st;
    full.err = c.err();
    full.wall_s = std::chrono::duration<double>(t2 - t0).count();
    after_first_commit_s = std::chrono::duration<double>(t2 - t1).count();
  }
  ASSERT_EQ(full.status, 0) << full.err;
  // the uninterrupted run reports every batch
  const Committed all = last_committed(full.err);
  EXPECT_EQ(all.lines, kEpisodes / kBatch);
  EXPECT_EQ(all.episodes, kEpisodes);
  const std::string reference = export_csv(reference_db);
  ASSERT_GT(reference.size(), 1000u);

  // the kill moments: drawn from a fixed seed, scaled to how long the uninterrupted run took on
  // this machine now (so kills land at the same stages of a run on a fast or a loaded machine)
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> from_start_s(0.0, 0.35 * full.wall_s);
  std::uniform_real_distribution<double> after_commit_s(0.0, 0.5 * after_first_commit_s);
  int kills = 0, runs = 0, mid_run_kills = 0, kills_before_a_commit = 0;
  while (kills < kKills) {
    // one run, killed again and again until an incarnation finishes it
    const std::string db = path("run" + std::to_string(++runs) + ".db");
    long long done_before = 0;
    for (int incarnation = 0;; ++incarnation) {
      const bool resume = inspect(db).run_target.has_value();
      const std::string tag = db + "." + std::to_string(incarnation);
      std::optional<int> status;
      double delay = 0;
      {
        Child c(pretrain(db, resume), dir_, tag + ".out", tag + ".err");
        if (kills < kKills) {
          // every fourth kill from the start, the others after the incarnation's first commit
          const bool early = kills % 4 == 0;
          if (!early) wait_for_first_commit(c, tag + ".err", kTimeout);
          delay = early ? from_start_s(rng) : after_commit_s(rng);
          status = c.wait_for(delay);
          if (!status) {
            status = c.kill(SIGKILL);
            ++kills;
          }
        } else {
          status = c.wait_for(kTimeout);
        }
        ASSERT_TRUE(status) << "pretraining hung: " << c.err();
      }
      const std::string err = calfree::test::read_text(tag + ".err");
      const Committed reported = last_committed(err);
      const FileState file = inspect(db);
      SCOPED_TRACE("run " + std::to_string(runs) + ", incarnation " + std::to_string(incarnation) +
                   (resume ? " (--resume)" : "") + ", killed after " + std::to_string(delay) +
                   " s, exit " + std::to_string(*status) + "\nstderr:\n" + err);
      ASSERT_TRUE(*status == 0 || *status == 128 + SIGKILL);
      // a path is either absent or a complete database; only a kill before the file was made
      // leaves none
      if (!file.exists) {
        EXPECT_EQ(reported.lines, 0);
        continue;
      }
      ASSERT_EQ(file.integrity, "ok");
      ASSERT_TRUE(file.done.has_value() || reported.lines == 0);
      const long long done = file.done.value_or(0);
      // every batch reported committed is in the file (later ones may be too: the kill can land
      // between the commit and its line)
      EXPECT_GE(done, reported.episodes);
      EXPECT_GE(file.cells, reported.cells);
      EXPECT_GE(done, done_before) << "the file lost committed episodes";
      EXPECT_TRUE(done % kBatch == 0 || done == kEpisodes) << "not a batch boundary: " << done;
      if (*status != 0 && done > 0 && done < kEpisodes) ++mid_run_kills;
      if (*status != 0 && reported.lines == 0) ++kills_before_a_commit;
      done_before = done;
      if (*status == 0) {
        EXPECT_EQ(done, kEpisodes);
        break;
      }
    }
    // the run, killed and resumed, reached the uninterrupted run's database
    EXPECT_EQ(export_csv(db), reference) << db;
  }
  EXPECT_EQ(kills, kKills);
  // most kills landed in the middle of a run, with batches committed before them and after
  EXPECT_GE(mid_run_kills, kKills / 2);
  RecordProperty("kills_before_a_commit", kills_before_a_commit);
  RecordProperty("reference_run_s", std::to_string(full.wall_s));
  RecordProperty("reference_after_first_commit_s", std::to_string(after_first_commit_s));
  RecordProperty("runs", runs);
  RecordProperty("mid_run_kills", mid_run_kills);
}

// One writer at a time (learning/database_file.hpp): while one `calfree pretrain` writes a file,
// a second writer of any seed is refused at once (exit 2, naming the holder's pid and command),
// readers (db stats, eval, a merge reading it) work and see committed batches, and a SIGKILL of
// the writer releases the file to the next one, whose run alone is then recorded.
TEST_F(CrashSafety, OneWriterAtATimeReadersDuringARunAndAKilledWriterReleasesTheFile) {
  const std::string db = path("shared.db");
  auto writer = [&](int seed, int episodes) {
    return std::vector<std::string>{kBin,
                                    "--log-level",
                                    "debug",
                                    "pretrain",
                                    "-c",
                                    config(),
                                    "-t",
                                    "1",
                                    "-n",
                                    std::to_string(episodes),
                                    "--seed",
                                    std::to_string(seed),
                                    "--no-report",
                                    "--db",
                                    db};
  };
  auto stats = [&] {
    const Result r = run_for({kBin, "db", "stats", db, "--check", "--json"}, dir_, kTimeout);
    EXPECT_EQ(r.status, 0) << r.err;
    return r.status == 0 ? nlohmann::json::parse(r.out) : nlohmann::json();
  };
  // a run far longer than this test: it ends by the SIGKILL below
  Child first(writer(1, 1'000'000), dir_, db + ".1.out", db + ".1.err");
  ASSERT_TRUE(wait_for_first_commit(first, db + ".1.err", kTimeout)) << first.err();

  for (int seed : {2, 3, 4}) {
    const Result r = run_for(writer(seed, 100), dir_, kTimeout);
    SCOPED_TRACE("second writer, seed " + std::to_string(seed) + ":\n" + r.err);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find(db + ": being written by pid " + std::to_string(first.pid()) + " (" +
                         kBin + " --log-level debug pretrain"),
              std::string::npos);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line";
    EXPECT_LT(r.wall_s, 20) << "refused at once, not after a wait";
  }
  ASSERT_TRUE(first.running()) << "the refusals disturbed the writer: " << first.err();

  // readers during the run: each sees whole batches, more of them as the run goes on
  long long seen = 0;
  for (int i = 0; i < 3; ++i) {
    const nlohmann::json s = stats();
    const long long done = std::stoll(s["meta"]["episodes_done"].get<std::string>());
    EXPECT_EQ(done % kBatch, 0) << "a reader saw part of a batch";
    EXPECT_GE(done, seen);
    EXPECT_GT(s["cells"].get<long long>(), 0);
    seen = done;
  }
  const Result eval =
      run_for({kBin, "eval", "-c", config(), "-n", "10", "--db", db}, dir_, kTimeout);
  EXPECT_EQ(eval.status, 0) << eval.err;
  // a merge reads the file being written; into it, it is refused like any taken path
  const std::string other = path("other.db");
  ASSERT_EQ(run_for(writer(5, 40), dir_, kTimeout).status, 2);  // still busy: prove the lock
  {
    std::vector<std::string> w = writer(5, 40);
    w[w.size() - 1] = other;
    ASSERT_EQ(run_for(w, dir_, kTimeout).status, 0);
  }
  EXPECT_EQ(
      run_for({kBin, "db", "merge", db, other, "-o", path("merged.db")}, dir_, kTimeout).status, 0);
  const Result into = run_for({kBin, "db", "merge", db, other, "-o", db}, dir_, kTimeout);
  EXPECT_EQ(into.status, 2) << into.err;
  EXPECT_NE(into.err.find("already exists"), std::string::npos) << into.err;

  // SIGKILL: the kernel drops the lock with the process
  ASSERT_TRUE(first.running()) << first.err();
  first.kill(SIGKILL);
  const FileState killed = inspect(db);
  ASSERT_EQ(killed.integrity, "ok");
  ASSERT_TRUE(killed.done.has_value());
  const Result next = run_for(writer(2, 80), dir_, kTimeout);
  ASSERT_EQ(next.status, 0) << next.err;
  const nlohmann::json after = stats();
  // the resume state is the new run's alone, continuing the killed run's committed episodes
  EXPECT_EQ(after["meta"]["run_seed"], "2");
  EXPECT_EQ(after["meta"]["run_start"], std::to_string(*killed.done));
  EXPECT_EQ(after["meta"]["episodes_done"], std::to_string(*killed.done + 80));
  EXPECT_EQ(after["meta"]["episodes_target"], std::to_string(*killed.done + 80));
  // and the last process to close the file removed SQLite's side files
  EXPECT_FALSE(fs::exists(db + "-wal"));
  EXPECT_FALSE(fs::exists(db + "-shm"));
}

}  // namespace
