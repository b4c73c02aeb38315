// The SQLite store: round trip, meta values, atomic creation, every refusal (and that a refused
// file is left byte for byte as it was), a writer killed mid-write, and the db tools.
#include <calfree/learning/database_file.hpp>
#include <calfree/learning/database_tools.hpp>
#include <support/files.hpp>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <sys/wait.h>
#include <unistd.h>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <regex>
#include <sstream>

namespace calfree {
namespace {

namespace fs = std::filesystem;
using Reason = DatabaseRefused::Reason;
using test::read_text;
using test::write_file;

class DatabaseFileTest : public test::TempDirTest {};

Database random_db(int cells, std::uint64_t seed, GridSize grid = {}) {
  Database db(grid);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> idx(-9, 9);
  std::normal_distribution<double> n(0, 50);
  for (int i = 0; db.size() < static_cast<std::size_t>(cells); ++i)
    db.add(Sample{Key{idx(rng), idx(rng), idx(rng), idx(rng)}, Vec3(n(rng), n(rng), n(rng)),
                  std::abs(n(rng)), Vec4(n(rng), n(rng), n(rng), n(rng)), i % 3 != 0},
           i);
  return db;
}

void expect_same(const Database& a, const Database& b) {
  ASSERT_EQ(a.size(), b.size());
  const auto sa = a.sorted(), sb = b.sorted();
  for (std::size_t i = 0; i < sa.size(); ++i) {
    EXPECT_EQ(sa[i].first, sb[i].first);
    EXPECT_EQ(sa[i].second.mean_mm, sb[i].second.mean_mm);  // bit-exact: REAL is a double
    EXPECT_EQ(sa[i].second.m2, sb[i].second.m2);
    EXPECT_EQ(sa[i].second.count, sb[i].second.count);
    EXPECT_EQ(sa[i].second.best_J, sb[i].second.best_J);
    EXPECT_EQ(sa[i].second.updated, sb[i].second.updated);
    EXPECT_EQ(sa[i].second.fit_count, sb[i].second.fit_count);
    EXPECT_EQ(sa[i].second.fit_px, sb[i].second.fit_px);
    EXPECT_EQ(sa[i].second.fit_mm, sb[i].second.fit_mm);
    EXPECT_EQ(sa[i].second.fit_pp, sb[i].second.fit_pp);
    EXPECT_EQ(sa[i].second.fit_pd, sb[i].second.fit_pd);
  }
}

// Runs `f`, expects DatabaseRefused with `reason` and a message matching `pattern`.
template <typename F>
void expect_refused(F&& f, Reason reason, const std::string& pattern) {
  try {
    f();
    ADD_FAILURE() << "not refused; wanted " << to_string(reason);
  } catch (const DatabaseRefused& e) {
    EXPECT_EQ(e.reason(), reason) << e.what();
    EXPECT_TRUE(std::regex_search(e.what(), std::regex(pattern))) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line";
  }
}

void raw_sql(const std::string& p, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

TEST_F(DatabaseFileTest, RoundTripIsBitExact) {
  const Database db = random_db(500, 1);
  {
    DatabaseFile f = DatabaseFile::open(path("a.db"), GridSize{}, "fp1");
    EXPECT_TRUE(f.created());
    EXPECT_FALSE(f.read_only());
    f.commit_all(db, {{"episodes_done", "42"}});
  }
  const DatabaseFile g = DatabaseFile::open_existing(path("a.db"));
  EXPECT_TRUE(g.read_only());
  EXPECT_EQ(g.schema_version(), kDatabaseSchemaVersion);
  EXPECT_EQ(g.grid().rows, 13);
  EXPECT_EQ(g.grid().cols, 20);
  EXPECT_EQ(g.fingerprint(), "fp1");
  EXPECT_EQ(g.cell_count(), 500);
  EXPECT_EQ(g.meta("episodes_done"), "42");
  EXPECT_EQ(g.meta("no such key"), std::nullopt);
  EXPECT_EQ(g.meta(), (MetaValues{{"episodes_done", "42"}}));
  expect_same(g.load(), db);
  EXPECT_NO_THROW(g.check_integrity());
}

TEST_F(DatabaseFileTest, BatchesUpsertAndCommitAllReplaces) {
  DatabaseFile f = DatabaseFile::open(path("a.db"), GridSize{}, "fp");
  Database db;
  db.add(Sample{Key{1, 2, 3, 4}, Vec3(1, 1, 1), 3}, 1);
  db.add(Sample{Key{0, 0, 0, 0}, Vec3(0, 0, 0), 1}, 1);
  f.commit_cells(db.sorted(), {{"episodes_done", "1"}, {"run_seed", "7"}});
  db.add(Sample{Key{1, 2, 3, 4}, Vec3(3, 3, 3), 2}, 2);
  f.commit_cells({{Key{1, 2, 3, 4}, *db.find(Key{1, 2, 3, 4})}}, {{"episodes_done", "2"}});
  Database back = f.load();
  EXPECT_EQ(back.size(), 2u);
  EXPECT_EQ(back.find(Key{1, 2, 3, 4})->count, 2);
  EXPECT_EQ(back.find(Key{1, 2, 3, 4})->mean_mm, Vec3(2, 2, 2));
  EXPECT_EQ(f.meta("episodes_done"), "2");
  EXPECT_EQ(f.meta("run_seed"), "7");
  Database only;
  only.add(Sample{Key{5, 5, 5, 5}, Vec3(5, 5, 5), 5}, 3);
  f.commit_all(only);
  back = f.load();
  EXPECT_EQ(back.size(), 1u);
  EXPECT_NE(back.find(Key{5, 5, 5, 5}), nullptr);
  EXPECT_EQ(f.meta("episodes_done"), "2");  // meta kept
  f.set_meta("episodes_done", "3");
  EXPECT_EQ(f.meta("episodes_done"), "3");
}

TEST_F(DatabaseFileTest, RejectsBadWrites) {
  DatabaseFile f = DatabaseFile::open(path("a.db"), GridSize{}, "fp");
  EXPECT_THROW(f.set_meta("grid_rows", "3"), std::invalid_argument);
  EXPECT_THROW(f.set_meta("fingerprint", "x"), std::invalid_argument);
  EXPECT_THROW(f.commit_cells({{Key{}, Cell{}}}), std::invalid_argument);  // count 0
  EXPECT_THROW(f.commit_all(Database(GridSize{10, 10})), std::invalid_argument);
  EXPECT_EQ(f.grid().rows, 13);
  DatabaseFile r = DatabaseFile::open_existing(path("a.db"));
  EXPECT_THROW(r.set_meta("x", "y"), std::logic_error);
}

TEST_F(DatabaseFileTest, CreateIsAtomicAndNeverReplaces) {
  const Database db = random_db(20, 2);
  DatabaseFile::create(path("c.db"), GridSize{}, "fp", &db, {{"k", "v"}});
  expect_same(DatabaseFile::open_existing(path("c.db")).load(), db);
  const std::string before = read_text(path("c.db"));
  expect_refused([&] { DatabaseFile::create(path("c.db"), GridSize{}, "fp"); }, Reason::Exists,
                 "c\\.db: already exists");
  EXPECT_EQ(read_text(path("c.db")), before);
  // no temporary left behind
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_))
    files += e.path().filename().string().find(".tmp-") != std::string::npos;
  EXPECT_EQ(files, 0);
  // a missing folder is a backend failure, not a refusal
  EXPECT_THROW(DatabaseFile::create(path("nodir/x.db"), GridSize{}, "fp"), BackendError);
}

// One writer at a time, in this process as across processes (the crash-safety test runs real
// ones): a second writer is refused while the first lives, readers are not, and the file is free
// again once the writer is gone.
TEST_F(DatabaseFileTest, OneWriterAtATime) {
  const Database db = random_db(20, 3);
  std::optional<DatabaseFile> w(DatabaseFile::open(path("w.db"), GridSize{}, "fp"));
  w->commit_all(db);
  expect_refused([&] { DatabaseFile::open(path("w.db"), GridSize{}, "fp"); }, Reason::Busy,
                 "w\\.db: being written by pid " + std::to_string(::getpid()) + " \\(");
  // migrating a file already at this schema writes nothing, so it needs no lock
  EXPECT_EQ(DatabaseFile::migrate(path("w.db")), kDatabaseSchemaVersion);
  // readers: the committed cells, while the writer holds the file
  expect_same(DatabaseFile::open_existing(path("w.db")).load(), db);
  w.reset();
  EXPECT_NO_THROW(DatabaseFile::open(path("w.db"), GridSize{}, "fp"));
}

// A reader that closes the file last removes SQLite's -wal and -shm (a read-only connection
// would leave them, empty, beside the database).
TEST_F(DatabaseFileTest, ReadersLeaveNoSideFiles) {
  const Database db = random_db(20, 4);
  DatabaseFile::create(path("r.db"), GridSize{}, "fp", &db);
  for (int i = 0; i < 2; ++i) {
    expect_same(DatabaseFile::open_existing(path("r.db")).load(), db);
    EXPECT_FALSE(fs::exists(path("r.db-wal")));
    EXPECT_FALSE(fs::exists(path("r.db-shm")));
  }
  // a file the reader may not write (read-only permission bits; root ignores them, so the
  // folder's are no help either) is still read
  fs::permissions(path("r.db"), fs::perms::owner_read, fs::perm_options::replace);
  expect_same(DatabaseFile::open_existing(path("r.db")).load(), db);
}

TEST_F(DatabaseFileTest, OpenExistingRefusesAMissingFile) {
  expect_refused([&] { DatabaseFile::open_existing(path("none.db")); }, Reason::Missing,
                 "none\\.db: no such database file");
}

// Each refusal of open() and open_existing() leaves the file byte for byte as it was.
void expect_untouched_refusal(const std::string& p, Reason reason, const std::string& pattern,
                              GridSize grid = {}, const std::string& fp = "fp") {
  const std::string before = read_text(p);
  const auto mtime = fs::last_write_time(p);
  expect_refused([&] { DatabaseFile::open(p, grid, fp); }, reason, pattern);
  if (reason != Reason::Grid && reason != Reason::Fingerprint)
    expect_refused([&] { DatabaseFile::open_existing(p); }, reason, pattern);
  EXPECT_EQ(read_text(p), before);
  EXPECT_EQ(fs::last_write_time(p), mtime);
}

TEST_F(DatabaseFileTest, RefusesFilesThatAreNotCalfreeDatabases) {
  write_file(path("text.db"), "ax,ay\n1,2\n");
  expect_untouched_refusal(path("text.db"), Reason::NotCalfree,
                           "text\\.db: not a calfree database \\(not an SQLite file\\)");
  write_file(path("empty.db"), "");
  expect_untouched_refusal(path("empty.db"), Reason::NotCalfree, "an empty file");
  std::string junk(8192, '\0');
  std::mt19937 rng(5);
  for (char& c : junk) c = static_cast<char>(rng());
  write_file(path("junk.db"), junk);
  expect_untouched_refusal(path("junk.db"), Reason::NotCalfree, "not an SQLite file");
  raw_sql(path("other.db"), "CREATE TABLE t (a INTEGER); INSERT INTO t VALUES (1);");
  expect_untouched_refusal(path("other.db"), Reason::NotCalfree,
                           "an SQLite file of another application");
  // our application id, but not our tables, or a meta table naming someone else
  raw_sql(path("noid.db"), "PRAGMA application_id = 1128678466; CREATE TABLE t (a INTEGER);");
  expect_untouched_refusal(path("noid.db"), Reason::NotCalfree, "without calfree's tables");
  raw_sql(path("meta.db"),
          "PRAGMA application_id = 1128678466; CREATE TABLE meta (key TEXT, value TEXT);"
          "INSERT INTO meta VALUES ('application', 'other');");
  expect_untouched_refusal(path("meta.db"), Reason::NotCalfree, "does not name calfree");
  fs::create_directories(path("adir.db"));
  expect_refused([&] { DatabaseFile::open(path("adir.db"), GridSize{}, "fp"); }, Reason::NotCalfree,
                 "not a regular file");
}

TEST_F(DatabaseFileTest, RefusesDamagedFiles) {
  const Database db = random_db(3000, 3);
  DatabaseFile::create(path("good.db"), GridSize{}, "fp", &db);
  const std::string good = read_text(path("good.db"));
  ASSERT_GT(good.size(), 20u * 4096u);
  // a page in the middle overwritten with noise
  {
    std::string bad = good;
    std::mt19937 rng(9);
    for (std::size_t i = 8 * 4096; i < 9 * 4096; ++i) bad[i] = static_cast<char>(rng());
    write_file(path("noise.db"), bad);
    expect_untouched_refusal(path("noise.db"), Reason::Damaged, "noise\\.db: damaged database");
  }
  // cut short
  write_file(path("short.db"), good.substr(0, good.size() / 2));
  expect_untouched_refusal(path("short.db"), Reason::Damaged, "short\\.db: damaged database");
  // a page's header bytes broken
  {
    std::string bad = good;
    for (std::size_t i = 5 * 4096; i < 5 * 4096 + 12; ++i) bad[i] = '\x7f';
    write_file(path("header.db"), bad);
    expect_untouched_refusal(path("header.db"), Reason::Damaged, "damaged database");
  }
  // well-formed SQLite, malformed row: found when the cells are loaded
  DatabaseFile::create(path("row.db"), GridSize{}, "fp", &db);
  raw_sql(path("row.db"), "UPDATE cells SET count = 0 WHERE ax = (SELECT min(ax) FROM cells);");
  const DatabaseFile row = DatabaseFile::open_existing(path("row.db"));
  expect_refused([&] { row.load(); }, Reason::Damaged, "malformed cell row");
  // meta with a non-number
  DatabaseFile::create(path("meta.db"), GridSize{}, "fp");
  raw_sql(path("meta.db"), "UPDATE meta SET value = 'x' WHERE key = 'grid_rows';");
  expect_untouched_refusal(path("meta.db"), Reason::Damaged, "grid_rows");
}

// Found by fuzz/database_file_fuzzer: a file claiming to be calfree's whose tables lack a column,
// or whose SQLite schema format SQLite cannot read, failed with BackendError ("cannot prepare",
// exit 1) instead of being refused as damaged.
TEST_F(DatabaseFileTest, RefusesFilesWhoseTablesAreNotCalfreesLayout) {
  const Database db = random_db(20, 4);
  DatabaseFile::create(path("cells.db"), GridSize{}, "fp", &db);
  raw_sql(path("cells.db"), "ALTER TABLE cells RENAME COLUMN m2x TO other;");
  const DatabaseFile cells = DatabaseFile::open_existing(path("cells.db"));
  expect_refused([&] { cells.load(); }, Reason::Damaged, "damaged database \\(no such column: m2x");

  DatabaseFile::create(path("meta.db"), GridSize{}, "fp");
  raw_sql(path("meta.db"), "ALTER TABLE meta RENAME COLUMN value TO v;");
  expect_untouched_refusal(path("meta.db"), Reason::Damaged, "no such column: value");

  DatabaseFile::create(path("format.db"), GridSize{}, "fp");
  {
    // header offset 44, u32 big-endian: the schema format number; SQLite knows 1..4
    std::fstream f(path("format.db"), std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(47);
    f.put('\x09');
  }
  expect_untouched_refusal(path("format.db"), Reason::Damaged, "unsupported file format");

  // found by fuzz/database_file_fuzzer (fuzz/regressions/database_file_fuzzer/): header offset
  // 18, the write version, past 2 makes SQLite open the file read-only; pretraining's first
  // write failed with a BackendError ("attempt to write a readonly database"), as if the disk had
  // failed
  DatabaseFile::create(path("version.db"), GridSize{}, "fp");
  {
    std::fstream f(path("version.db"), std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(18);
    f.put('\xf9');
  }
  expect_untouched_refusal(
      path("version.db"), Reason::Damaged,
      "damaged database \\(SQLite file format versions 249/[12], expected 1 or 2\\)");
}

// Found by fuzz/database_file_fuzzer from its boundary seeds: a grid past the 16-bit key range
// overflowed Database::key_space() (UB in `calfree db stats`), 2^32 + 13 rows read as 13, and
// counts near 2^63 overflowed when summed (samples, merge).
TEST_F(DatabaseFileTest, RefusesGridsAndCountsBeyondWhatTheTypesHold) {
  DatabaseFile::create(path("huge.db"), GridSize{}, "fp");
  raw_sql(path("huge.db"),
          "UPDATE meta SET value = '100000' WHERE key IN ('grid_rows', 'grid_cols');");
  expect_untouched_refusal(path("huge.db"), Reason::Damaged,
                           "damaged database \\(grid 100000 x 100000\\)");
  DatabaseFile::create(path("wrap.db"), GridSize{13, 20}, "fp");
  raw_sql(path("wrap.db"), "UPDATE meta SET value = '4294967309' WHERE key = 'grid_rows';");
  expect_untouched_refusal(path("wrap.db"), Reason::Damaged,
                           "damaged database \\(grid 4294967309 x 20\\)");

  const Database db = random_db(10, 6);
  DatabaseFile::create(path("count.db"), GridSize{}, "fp", &db);
  raw_sql(path("count.db"), "UPDATE cells SET count = 4611686018427387904;");
  const DatabaseFile count = DatabaseFile::open_existing(path("count.db"));
  expect_refused([&] { count.load(); }, Reason::Damaged, "malformed cell row");
  // and the writer keeps to the same range
  DatabaseFile w = DatabaseFile::open(path("w.db"), GridSize{}, "fp");
  Cell big;
  big.count = std::int64_t{1} << 41;
  EXPECT_THROW(w.commit_cells({{Key{}, big}}), std::invalid_argument);
}

TEST_F(DatabaseFileTest, RefusesANewerSchemaVersion) {
  DatabaseFile::create(path("v3.db"), GridSize{}, "fp");
  raw_sql(path("v3.db"), "UPDATE meta SET value = '3' WHERE key = 'schema_version';");
  expect_untouched_refusal(path("v3.db"), Reason::SchemaVersion,
                           "v3\\.db: has database schema version 3, this calfree is older and "
                           "reads 1 to 2");
}

// A file exactly as calfree wrote schema version 1 (before the affine answers).
void write_schema1_file(const std::string& p) {
  raw_sql(p,
          "PRAGMA application_id = 1128678466; PRAGMA user_version = 1;"
          "CREATE TABLE meta (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL) WITHOUT ROWID;"
          "CREATE TABLE cells (ax INTEGER NOT NULL, ay INTEGER NOT NULL, bx INTEGER NOT NULL,"
          " by INTEGER NOT NULL, dx REAL NOT NULL, dy REAL NOT NULL, dz REAL NOT NULL,"
          " m2x REAL NOT NULL, m2y REAL NOT NULL, m2z REAL NOT NULL, count INTEGER NOT NULL,"
          " best_j REAL NOT NULL, updated INTEGER NOT NULL, PRIMARY KEY (ax, ay, bx, by))"
          " WITHOUT ROWID;"
          "INSERT INTO meta VALUES ('application', 'calfree'), ('schema_version', '1'),"
          " ('grid_rows', '13'), ('grid_cols', '20'), ('fingerprint', 'fp'),"
          " ('episodes_done', '7');"
          "INSERT INTO cells VALUES (1, -2, 3, 0, 10.5, -4, 60, 8, 2, 1, 3, 21.5, 7),"
          " (0, 0, 0, 0, 1, 2, 3, 0, 0, 0, 1, 30, 2);"
          "PRAGMA journal_mode = WAL;");
}

TEST_F(DatabaseFileTest, ReadsASchema1FileAsItIsAndMigratesItForWriting) {
  write_schema1_file(path("v1.db"));
  const std::string before = read_text(path("v1.db"));
  {
    const DatabaseFile r = DatabaseFile::open_existing(path("v1.db"));
    EXPECT_EQ(r.schema_version(), 1);
    const Database db = r.load();
    ASSERT_EQ(db.size(), 2u);
    const Cell* c = db.find(Key{1, -2, 3, 0});
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->mean_mm, Vec3(10.5, -4, 60));
    EXPECT_EQ(c->count, 3);
    EXPECT_EQ(c->fit_count, 0);  // no offsets: the cell answers with its mean
  }
  EXPECT_EQ(read_text(path("v1.db")), before) << "a read-only open left the file as it was";
  {
    DatabaseFile w = DatabaseFile::open(path("v1.db"), GridSize{}, "fp");
    EXPECT_EQ(w.migrated_from(), 1);
    EXPECT_EQ(w.schema_version(), kDatabaseSchemaVersion);
    EXPECT_EQ(w.meta("episodes_done"), "7");
    Database db = w.load();
    EXPECT_EQ(db.find(Key{1, -2, 3, 0})->mean_mm, Vec3(10.5, -4, 60));
    db.add(Sample{Key{0, 0, 0, 0}, Vec3(3, 2, 1), 9, Vec4(1, 2, 3, 4), true}, 8);
    w.commit_all(db);
  }
  const DatabaseFile again = DatabaseFile::open(path("v1.db"), GridSize{}, "fp");
  EXPECT_EQ(again.migrated_from(), 0);
  EXPECT_EQ(again.schema_version(), kDatabaseSchemaVersion);
  const Cell* c = again.load().find(Key{0, 0, 0, 0});
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->count, 2);
  EXPECT_EQ(c->fit_count, 1);
  EXPECT_EQ(c->fit_px, Vec4(1, 2, 3, 4));
}

TEST_F(DatabaseFileTest, MigrateConvertsOnceAndLeavesACurrentFileAlone) {
  write_schema1_file(path("m.db"));
  EXPECT_EQ(DatabaseFile::migrate(path("m.db")), 1);
  EXPECT_EQ(DatabaseFile::open_existing(path("m.db")).schema_version(), kDatabaseSchemaVersion);
  const std::string after = read_text(path("m.db"));
  EXPECT_EQ(DatabaseFile::migrate(path("m.db")), kDatabaseSchemaVersion);
  EXPECT_EQ(read_text(path("m.db")), after);
  EXPECT_EQ(DatabaseFile::open_existing(path("m.db")).load().size(), 2u);
}

TEST_F(DatabaseFileTest, RefusesAnotherGrid) {
  DatabaseFile::create(path("g.db"), GridSize{13, 20}, "fp");
  expect_untouched_refusal(path("g.db"), Reason::Grid,
                           "g\\.db: made for a 13 x 20 grid, this config uses 10 x 10",
                           GridSize{10, 10});
  EXPECT_NO_THROW(DatabaseFile::open_existing(path("g.db")));  // stats still read it
}

TEST_F(DatabaseFileTest, RefusesAnotherFingerprint) {
  DatabaseFile::create(path("f.db"), GridSize{}, "abc123");
  expect_untouched_refusal(path("f.db"), Reason::Fingerprint,
                           "f\\.db: made with another camera/robot config: fingerprint abc123, "
                           "this config: def456",
                           GridSize{}, "def456");
}

// A writer commits numbered batches and acknowledges each through a pipe; it is killed with
// SIGKILL at a random moment. The file must open and hold batches 1..B exactly, B at least the
// last acknowledged batch, and nothing of batch B + 1.
TEST_F(DatabaseFileTest, KilledWriterLeavesEveryCommittedBatch) {
  constexpr int kCellsPerBatch = 40;
  const std::string p = path("kill.db");
  DatabaseFile::create(p, GridSize{}, "fp");
  std::mt19937 rng(1234);
  for (int round = 0; round < 4; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      try {
        DatabaseFile f = DatabaseFile::open(p, GridSize{}, "fp");
        const int start = std::stoi(f.meta("batch").value_or("0")) + 1;
        for (int b = start;; ++b) {
          std::vector<std::pair<Key, Cell>> cells;
          for (int i = 0; i < kCellsPerBatch; ++i) {
            Cell c;
            c.mean_mm = Vec3(b, i, b + i);
            c.count = b;
            c.best_J = i;
            c.updated = b;
            cells.emplace_back(Key{b, i, 0, 0}, c);
          }
          Cell counter;
          counter.count = b;  // one cell rewritten by every batch
          counter.updated = b;
          cells.emplace_back(Key{-1, -1, -1, -1}, counter);
          f.commit_cells(cells, {{"batch", std::to_string(b)}});
          if (::write(fds[1], &b, sizeof b) != sizeof b) ::_exit(4);
        }
      } catch (...) {
        ::_exit(3);
      }
    }
    ::close(fds[1]);
    int acked = 0, got = 0;
    const int wait_for = 3 + static_cast<int>(rng() % 10);
    while (acked < wait_for && ::read(fds[0], &got, sizeof got) == sizeof got) acked = got;
    ::usleep(rng() % 3000);  // somewhere inside a later commit, or between two
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer ended by itself, status " << status;
    while (::read(fds[0], &got, sizeof got) == sizeof got) acked = got;
    ::close(fds[0]);
    ASSERT_GT(acked, 0);

    const DatabaseFile f = DatabaseFile::open_existing(p);
    EXPECT_NO_THROW(f.check_integrity());
    const int batch = std::stoi(f.meta("batch").value());
    EXPECT_GE(batch, acked);
    EXPECT_LE(batch, acked + 1);  // at most the one in flight when the ack was not yet written
    const Database db = f.load();
    EXPECT_EQ(db.size(), static_cast<std::size_t>(batch * kCellsPerBatch + 1));
    EXPECT_EQ(db.find(Key{-1, -1, -1, -1})->count, batch);
    for (int b = 1; b <= batch + 1; ++b)
      for (int i = 0; i < kCellsPerBatch; ++i) {
        const Cell* c = db.find(Key{b, i, 0, 0});
        if (b > batch) {
          EXPECT_EQ(c, nullptr) << "part of an uncommitted batch";
          continue;
        }
        ASSERT_NE(c, nullptr) << "batch " << b << " cell " << i;
        EXPECT_EQ(c->mean_mm, Vec3(b, i, b + i));
        EXPECT_EQ(c->count, b);
      }
  }
}

TEST_F(DatabaseFileTest, StatsCountCellsSamplesCoverageAndSpread) {
  Database db;
  db.add(Sample{Key{0, 0, 0, 0}, Vec3(0, 0, 0), 2}, 1);
  db.add(Sample{Key{0, 0, 0, 0}, Vec3(2, 0, 0), 4}, 2);
  db.add(Sample{Key{1, 0, 0, 0}, Vec3(30, 40, 0), 5}, 3);
  DatabaseFile::create(path("s.db"), GridSize{}, "fp9", &db, {{"episodes_done", "3"}});
  const DatabaseStats s = database_stats(DatabaseFile::open_existing(path("s.db")));
  EXPECT_EQ(s.cells, 2);
  EXPECT_EQ(s.samples, 3);
  EXPECT_EQ(s.key_space, 260 * 260);
  EXPECT_DOUBLE_EQ(s.coverage, 2.0 / (260 * 260));
  EXPECT_EQ(s.cells_with_spread, 1);
  EXPECT_DOUBLE_EQ(s.spread_mean_mm, std::sqrt(2.0));  // sample std of {0, 2}
  EXPECT_DOUBLE_EQ(s.deviation_max_mm, 50);
  EXPECT_EQ(s.samples_per_cell_max, 2);
  EXPECT_EQ(s.fingerprint, "fp9");
  const nlohmann::json j = to_json(s);
  EXPECT_EQ(j["cells"], 2);
  EXPECT_EQ(j["grid"]["rows"], 13);
  EXPECT_EQ(j["meta"]["episodes_done"], "3");
  const std::string text = to_text(s);
  EXPECT_NE(text.find("cells        2 of 67600 keys"), std::string::npos) << text;
}

TEST_F(DatabaseFileTest, CsvExportIsStableAndInKeyOrder) {
  Database db;
  db.add(Sample{Key{1, 0, 0, 0}, Vec3(-0.0, 1.25, -3.5), 2}, 1);
  db.add(Sample{Key{-1, 2, 0, 0}, Vec3(1.0 / 3.0, 0, 0), 2}, 1);
  std::ostringstream out;
  write_csv(db, out);
  EXPECT_EQ(out.str(),
            "ax,ay,bx,by,dx_mm,dy_mm,dz_mm,sx_mm,sy_mm,sz_mm,count,best_J_px,updated,fit_count,"
            "p0_px,p1_px,p2_px,p3_px,b00_mm_px,b01_mm_px,b02_mm_px,b03_mm_px,b10_mm_px,b11_mm_px,"
            "b12_mm_px,b13_mm_px,b20_mm_px,b21_mm_px,b22_mm_px,b23_mm_px\n"
            "-1,2,0,0,0.333333,0.000000,0.000000,0.000000,0.000000,0.000000,1,2.000000,1,0,"
            "0.000000,0.000000,0.000000,0.000000,,,,,,,,,,,,\n"
            "1,0,0,0,0.000000,1.250000,-3.500000,0.000000,0.000000,0.000000,1,2.000000,1,0,"
            "0.000000,0.000000,0.000000,0.000000,,,,,,,,,,,,\n");
  // the same table, built in another order and through a file: the same text
  const Database big = random_db(300, 4);
  DatabaseFile::create(path("e.db"), GridSize{}, "fp", &big);
  Database shuffled;
  auto cells = big.sorted();
  std::mt19937 rng(2);
  std::shuffle(cells.begin(), cells.end(), rng);
  for (const auto& [k, c] : cells) shuffled.put(k, c);
  std::ostringstream a, b;
  write_csv(DatabaseFile::open_existing(path("e.db")).load(), a);
  write_csv(shuffled, b);
  EXPECT_EQ(a.str(), b.str());
  const nlohmann::json j = cells_json(big);
  ASSERT_EQ(j.size(), big.size());
  EXPECT_EQ(j[0]["ax"], big.sorted()[0].first.ax);
}

TEST_F(DatabaseFileTest, MergeFilesWeightsByCountsAndRefusesMismatches) {
  // the oracle does not merge: one table gets every sample of both files, one by one (the
  // samples of b after those of a, as merging b into a means)
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> idx(-3, 3);
  std::normal_distribution<double> n(0, 50);
  Database a, b, all;
  std::vector<Sample> of_b;
  for (int i = 0; i < 3000; ++i) {
    const Sample s{Key{idx(rng), idx(rng), idx(rng), idx(rng)}, Vec3(n(rng), n(rng), n(rng)),
                   std::abs(n(rng)), Vec4(n(rng), n(rng), n(rng), n(rng)), i % 3 != 0};
    if (i % 2) {
      b.add(s, i);
      of_b.push_back(s);
    } else {
      a.add(s, i);
      all.add(s, i);
    }
  }
  for (std::size_t k = 0; k < of_b.size(); ++k) all.add(of_b[k], 2 * static_cast<int>(k) + 1);
  DatabaseFile::create(path("a.db"), GridSize{}, "fp", &a);
  DatabaseFile::create(path("b.db"), GridSize{}, "fp", &b);
  const MergeSummary m = merge_files(path("a.db"), path("b.db"), path("c.db"));
  const DatabaseFile c = DatabaseFile::open_existing(path("c.db"));
  const Database got = c.load();
  ASSERT_EQ(got.size(), all.size());
  std::size_t shared = 0;
  for (const auto& [k, want] : all.sorted()) {
    const Cell* g = got.find(k);
    ASSERT_NE(g, nullptr);
    shared += a.find(k) && b.find(k);
    EXPECT_EQ(g->count, want.count);
    EXPECT_EQ(g->best_J, want.best_J);
    EXPECT_EQ(g->updated, want.updated);
    EXPECT_EQ(g->fit_count, want.fit_count);
    EXPECT_LT((g->mean_mm - want.mean_mm).norm(), 1e-9);
    EXPECT_LT((g->m2 - want.m2).norm(), 1e-6 * (1 + want.m2.norm()));
    EXPECT_LT((g->fit_px - want.fit_px).norm(), 1e-9);
    EXPECT_LT((g->fit_mm - want.fit_mm).norm(), 1e-9);
    EXPECT_LT((g->fit_pp - want.fit_pp).norm(), 1e-6 * (1 + want.fit_pp.norm()));
    EXPECT_LT((g->fit_pd - want.fit_pd).norm(), 1e-6 * (1 + want.fit_pd.norm()));
  }
  EXPECT_GT(shared, 100u) << "the files share too few cells to test the weighting";
  EXPECT_EQ(c.fingerprint(), "fp");
  EXPECT_TRUE(c.meta("merged_from").has_value());
  EXPECT_EQ(m.cells_out, static_cast<std::int64_t>(all.size()));
  EXPECT_EQ(m.shared, static_cast<std::int64_t>(shared));
  EXPECT_EQ(m.cells_a, static_cast<std::int64_t>(a.size()));
  EXPECT_EQ(to_json(m)["samples"], 3000);
  // the output is never replaced
  const std::string before = read_text(path("c.db"));
  expect_refused([&] { merge_files(path("a.db"), path("b.db"), path("c.db")); }, Reason::Exists,
                 "already exists");
  EXPECT_EQ(read_text(path("c.db")), before);
  DatabaseFile::create(path("g.db"), GridSize{10, 10}, "fp");
  expect_refused([&] { merge_files(path("a.db"), path("g.db"), path("x.db")); }, Reason::Grid,
                 "g\\.db: made for a 10 x 10 grid");
  DatabaseFile::create(path("f.db"), GridSize{}, "other");
  expect_refused([&] { merge_files(path("a.db"), path("f.db"), path("x.db")); },
                 Reason::Fingerprint, "fingerprint other");
  EXPECT_FALSE(fs::exists(path("x.db")));
}

}  // namespace
}  // namespace calfree
