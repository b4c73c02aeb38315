#include <calfree/learning/database_file.hpp>

#include <sqlite3.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace calfree {

namespace {

constexpr std::uint32_t kApplicationId = 0x43464442;  // "CFDB"
constexpr const char* kApplication = "calfree";
constexpr int kBusyTimeoutMs = 5000;
// Keys index cells relative to the tip in 16 bits (Database::put), so no grid has more cells
// across; a larger value in a file is damage (and would overflow Database::key_space()).
constexpr long long kMaxGridCells = 32768;
// Far beyond any pretraining (one sample per episode and cell), and small enough that counts
// add up (merge, samples()) without overflowing int64.
constexpr std::int64_t kMaxCellCount = std::int64_t{1} << 40;
const char* const kReserved[] = {"application", "schema_version", "grid_rows", "grid_cols",
                                 "fingerprint"};

// SQLite's check reports span lines ("*** in database main ***\nPage 9: ..."): one line here.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

bool reserved(const std::string& key) {
  for (const char* r : kReserved)
    if (key == r) return true;
  return false;
}

std::string grid_text(GridSize g) {
  return std::to_string(g.rows) + " x " + std::to_string(g.cols);
}

[[noreturn]] void refuse(DatabaseRefused::Reason reason, const std::string& path,
                         const std::string& what) {
  throw DatabaseRefused(reason, path + ": " + what);
}

// Turns an SQLite failure into the right exception: corruption is a refusal, the rest a backend
// failure (permissions, full disk, lock held too long).
[[noreturn]] void sqlite_fail(sqlite3* db, int rc, const std::string& path,
                              const std::string& what) {
  const int primary = rc & 0xff;
  const std::string msg = one_line(db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  if (primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB)
    refuse(DatabaseRefused::Reason::Damaged, path,
           "damaged database (" + msg + "); refusing to use it, the file is left as it is");
  throw BackendError(path + ": " + what + ": " + msg);
}

class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql, const std::string& path) : db_(db), path_(path) {
    const int rc = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
    if (rc != SQLITE_OK) {
      const std::string msg = sqlite3_errmsg(db);
      if (msg.rfind("no such table", 0) == 0)
        refuse(DatabaseRefused::Reason::NotCalfree, path,
               "not a calfree database (an SQLite file without calfree's tables); left as it is");
      // calfree's statements are fixed; one that does not compile against the file means the
      // file is not what it claims (a column missing, a schema format SQLite cannot read)
      if ((rc & 0xff) == SQLITE_ERROR)
        refuse(DatabaseRefused::Reason::Damaged, path,
               "damaged database (" + one_line(msg) +
                   "); refusing to use it, the file is left as it is");
      sqlite_fail(db, rc, path, std::string("cannot prepare \"") + sql + "\"");
    }
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  void bind(int i, std::int64_t v) { check(sqlite3_bind_int64(stmt_, i, v)); }
  void bind(int i, double v) { check(sqlite3_bind_double(stmt_, i, v)); }
  void bind(int i, const std::string& v) {
    check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  // true: a row is ready; false: done.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sqlite_fail(db_, rc, path_, "statement failed");
  }
  void run() {
    while (step()) {
    }
    sqlite3_reset(stmt_);
  }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  std::int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  double number(int col) const { return sqlite3_column_double(stmt_, col); }
  int type(int col) const { return sqlite3_column_type(stmt_, col); }
  std::string text(int col) const {
    const auto* p = sqlite3_column_text(stmt_, col);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)))
             : std::string();
  }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) sqlite_fail(db_, rc, path_, "cannot bind a value");
  }
  sqlite3* db_;
  const std::string& path_;
  sqlite3_stmt* stmt_ = nullptr;
};

void exec(sqlite3* db, const char* sql, const std::string& path) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    sqlite3_free(err);
    sqlite_fail(db, rc, path, std::string("\"") + sql + "\" failed");
  }
}

// One write transaction; rolls back unless commit() was reached.
class Transaction {
 public:
  Transaction(sqlite3* db, const std::string& path) : db_(db), path_(path) {
    exec(db_, "BEGIN IMMEDIATE", path_);
  }
  void commit() {
    exec(db_, "COMMIT", path_);
    done_ = true;
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }

 private:
  sqlite3* db_;
  const std::string& path_;
  bool done_ = false;
};

// What the first bytes of a file say, read without SQLite, so nothing foreign is ever opened
// by it (opening can roll back a hot journal, i.e. write).
void check_header(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) refuse(DatabaseRefused::Reason::Missing, path, "no such database file");
    throw BackendError(path + ": cannot stat: " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode))
    refuse(DatabaseRefused::Reason::NotCalfree, path,
           "not a calfree database (not a regular file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BackendError(path + ": cannot read: " + std::strerror(errno));
  unsigned char h[100] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = in.gcount();
  if (got == 0)
    refuse(DatabaseRefused::Reason::NotCalfree, path,
           "not a calfree database (an empty file); left as it is");
  if (got < static_cast<std::streamsize>(sizeof h) || std::memcmp(h, "SQLite format 3", 16) != 0)
    refuse(DatabaseRefused::Reason::NotCalfree, path,
           "not a calfree database (not an SQLite file); left as it is");
  const std::uint32_t app = (std::uint32_t{h[68]} << 24) | (std::uint32_t{h[69]} << 16) |
                            (std::uint32_t{h[70]} << 8) | std::uint32_t{h[71]};
  if (app != kApplicationId)
    refuse(DatabaseRefused::Reason::NotCalfree, path,
           "not a calfree database (an SQLite file of another application); left as it is");
  // offsets 18 and 19: the file format's write and read versions, 1 (rollback journal) or 2
  // (WAL). SQLite opens a file with a higher write version read-only, so pretraining would fail
  // at its first write, and refuses a higher read version.
  if (h[18] < 1 || h[18] > 2 || h[19] < 1 || h[19] > 2)
    refuse(DatabaseRefused::Reason::Damaged, path,
           "damaged database (SQLite file format versions " + std::to_string(h[18]) + "/" +
               std::to_string(h[19]) +
               ", expected 1 or 2); refusing to use it, the file is left as it is");
}

// Who holds the flock on the file `fd` refers to, from /proc/locks: "pid N (command line)", or
// "another process" where the kernel does not say (another pid namespace, no /proc).
std::string lock_holder(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return "another process";
  char id[64];
  std::snprintf(id, sizeof id, "%02x:%02x:%llu", major(st.st_dev), minor(st.st_dev),
                static_cast<unsigned long long>(st.st_ino));
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    // "1: FLOCK  ADVISORY  WRITE 4242 00:2f:1234 0 EOF"
    std::istringstream in(line);
    std::string n, kind, mode, rw, pid, file;
    if (!(in >> n >> kind >> mode >> rw >> pid >> file) || kind != "FLOCK" || file != id) continue;
    std::ifstream cmdline("/proc/" + pid + "/cmdline", std::ios::binary);
    std::string cmd((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
    while (!cmd.empty() && cmd.back() == '\0') cmd.pop_back();
    for (char& c : cmd)
      if (c == '\0') c = ' ';
    return "pid " + pid + (cmd.empty() ? "" : " (" + cmd + ")");
  }
  return "another process";
}

void sync_dir(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// rename(from, to) that never replaces `to`. false when `to` exists.
bool rename_no_replace(const std::string& from, const std::string& to) {
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return true;
  if (errno == EEXIST) return false;
  if (errno != EINVAL && errno != ENOSYS)
    throw BackendError(to + ": cannot move the new database into place: " + std::strerror(errno));
  // file systems without RENAME_NOREPLACE: a hard link fails on a taken name just the same
  if (::link(from.c_str(), to.c_str()) != 0) {
    if (errno == EEXIST) return false;
    throw BackendError(to + ": cannot move the new database into place: " + std::strerror(errno));
  }
  ::unlink(from.c_str());
  return true;
}

// The affine model's statistics are possible ones: counts within the cell's, finite, variances
// not negative.
bool valid_fit(const Cell& c) {
  return c.fit_count >= 0 && c.fit_count <= c.count && c.fit_px.allFinite() &&
         c.fit_mm.allFinite() && c.fit_pp.allFinite() && c.fit_pd.allFinite() &&
         (c.fit_pp.diagonal().array() >= 0).all();
}

void check_cell(const Key& k, const Cell& c) {
  for (int v : {k.ax, k.ay, k.bx, k.by})
    if (v < -32768 || v > 32767) throw std::invalid_argument("cell key index out of range");
  if (c.count < 1) throw std::invalid_argument("cell with count < 1 cannot be stored");
  if (c.count > kMaxCellCount)
    throw std::invalid_argument("cell with count over 2^40 cannot be stored");
  if (!c.mean_mm.allFinite() || !c.m2.allFinite() || !std::isfinite(c.best_J))
    throw std::invalid_argument("cell with a non-finite value cannot be stored");
  if (!valid_fit(c))
    throw std::invalid_argument("cell with an invalid affine model cannot be stored");
}

void check_meta_keys(const MetaValues& meta) {
  for (const auto& [k, v] : meta) {
    if (reserved(k)) throw std::invalid_argument("meta key '" + k + "' is reserved");
    if (k.empty()) throw std::invalid_argument("meta key is empty");
  }
}

// The cells table's columns, in the order load() and write_cells() use. Schema 1 had the first
// 13; schema 2 adds the affine model's sufficient statistics (Cell::fit_*): fit_count, the mean
// offsets p0..p3, the mean deviation f0..f2, the upper triangle of C_pp (pp00, pp01, ...) and
// C_pd (pd00 .. pd32).
constexpr int kSchema1Columns = 13;
const std::vector<std::string>& cell_columns() {
  static const std::vector<std::string> cols = [] {
    std::vector<std::string> c{"ax",  "ay",  "bx",  "by",    "dx",     "dy",     "dz",
                               "m2x", "m2y", "m2z", "count", "best_j", "updated"};
    c.push_back("fit_count");
    for (int i = 0; i < 4; ++i) c.push_back("p" + std::to_string(i));
    for (int i = 0; i < 3; ++i) c.push_back("f" + std::to_string(i));
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) c.push_back("pp" + std::to_string(i) + std::to_string(j));
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 3; ++j) c.push_back("pd" + std::to_string(i) + std::to_string(j));
    return c;
  }();
  return cols;
}

bool integer_column(const std::string& name) {
  return name == "ax" || name == "ay" || name == "bx" || name == "by" || name == "count" ||
         name == "updated" || name == "fit_count";
}

std::string column_list(int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += (i ? ", " : "") + cell_columns()[i];
  return out;
}

// Schema 2's columns beyond schema 1, as ALTER TABLE clauses (the migration) or CREATE TABLE
// column definitions.
std::string column_definition(const std::string& name) {
  return name + (integer_column(name) ? " INTEGER" : " REAL") + " NOT NULL DEFAULT 0";
}

std::string schema_sql() {
  std::string sql =
      "CREATE TABLE meta (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL) WITHOUT ROWID;"
      "CREATE TABLE cells (";
  for (const auto& c : cell_columns()) sql += column_definition(c) + ", ";
  return sql + "PRIMARY KEY (ax, ay, bx, by)) WITHOUT ROWID;";
}

}  // namespace

const char* to_string(DatabaseRefused::Reason reason) {
  using R = DatabaseRefused::Reason;
  switch (reason) {
    case R::Missing:
      return "missing";
    case R::Exists:
      return "exists";
    case R::NotCalfree:
      return "not_calfree";
    case R::Damaged:
      return "damaged";
    case R::SchemaVersion:
      return "schema_version";
    case R::Grid:
      return "grid";
    case R::Fingerprint:
      return "fingerprint";
    case R::Busy:
      return "busy";
  }
  return "?";
}

DatabaseFile::DatabaseFile(std::string path, sqlite3* db, bool read_only)
    : path_(std::move(path)), db_(db), read_only_(read_only) {}

DatabaseFile::DatabaseFile(DatabaseFile&& o) noexcept
    : path_(std::move(o.path_)),
      db_(std::exchange(o.db_, nullptr)),
      lock_fd_(std::exchange(o.lock_fd_, -1)),
      read_only_(o.read_only_),
      created_(o.created_),
      schema_version_(o.schema_version_),
      migrated_from_(o.migrated_from_),
      grid_(o.grid_),
      fingerprint_(std::move(o.fingerprint_)) {}

DatabaseFile& DatabaseFile::operator=(DatabaseFile&& o) noexcept {
  if (this != &o) {
    if (db_) sqlite3_close_v2(db_);
    if (lock_fd_ >= 0) ::close(lock_fd_);
    path_ = std::move(o.path_);
    db_ = std::exchange(o.db_, nullptr);
    lock_fd_ = std::exchange(o.lock_fd_, -1);
    read_only_ = o.read_only_;
    created_ = o.created_;
    schema_version_ = o.schema_version_;
    migrated_from_ = o.migrated_from_;
    grid_ = o.grid_;
    fingerprint_ = std::move(o.fingerprint_);
  }
  return *this;
}

DatabaseFile::~DatabaseFile() {
  if (db_) sqlite3_close_v2(db_);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // after the connection: the writer is gone first
}

DatabaseFile DatabaseFile::connect(const std::string& path, bool read_only) {
  sqlite3* db = nullptr;
  const int flags =
      (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db, flags, nullptr);
  DatabaseFile f(path, db, read_only);  // owns db from here, even on failure
  if (rc != SQLITE_OK) sqlite_fail(db, rc, path, "cannot open");
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, kBusyTimeoutMs);
  return f;
}

// Every check runs on a read-only connection: a refused file is never written (a read-write
// connection would checkpoint a leftover WAL into it when it closes).
DatabaseFile DatabaseFile::open_file(const std::string& path) {
  check_header(path);
  DatabaseFile f = connect(path, /*read_only=*/true);
  f.read_meta();
  {
    Stmt check(f.db_, "PRAGMA quick_check", path);
    if (check.step() && check.text(0) != "ok")
      refuse(DatabaseRefused::Reason::Damaged, path,
             "damaged database (quick_check: " + one_line(check.text(0)) +
                 "); refusing to use it, the file is left as it is");
  }
  if (f.schema_version_ > kDatabaseSchemaVersion ||
      f.schema_version_ < kOldestMigratableSchemaVersion)
    refuse(DatabaseRefused::Reason::SchemaVersion, path,
           "has database schema version " + std::to_string(f.schema_version_) + ", this calfree " +
               (f.schema_version_ > kDatabaseSchemaVersion ? "is older and " : "") + "reads " +
               std::to_string(kOldestMigratableSchemaVersion) + " to " +
               std::to_string(kDatabaseSchemaVersion));
  return f;
}

void DatabaseFile::lock_for_writing() {
  const int fd = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw BackendError(path_ + ": cannot open: " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::string holder = err == EWOULDBLOCK ? lock_holder(fd) : std::string();
    ::close(fd);
    if (err != EWOULDBLOCK)
      throw BackendError(path_ + ": cannot lock for writing: " + std::strerror(err));
    refuse(DatabaseRefused::Reason::Busy, path_,
           "being written by " + holder +
               "; one writer at a time: wait for it to end, or write another file and join "
               "the two with `calfree db merge`");
  }
  lock_fd_ = fd;
}

void DatabaseFile::make_writable() {
  lock_for_writing();
  DatabaseFile w = connect(path_, /*read_only=*/false);
  w.read_meta();
  if (w.grid_.rows != grid_.rows || w.grid_.cols != grid_.cols || w.fingerprint_ != fingerprint_)
    throw BackendError(path_ + ": changed while it was being opened");
  exec(w.db_, "PRAGMA journal_mode = WAL", path_);
  exec(w.db_, "PRAGMA synchronous = FULL", path_);
  if (w.schema_version_ < kDatabaseSchemaVersion) {
    // schema 1 -> 2, one transaction: the affine model's columns, zero (no sample of a schema-1
    // file carries image offsets, so its cells answer with their mean until new samples come)
    Transaction t(w.db_, path_);
    for (int i = kSchema1Columns; i < static_cast<int>(cell_columns().size()); ++i)
      exec(w.db_, ("ALTER TABLE cells ADD COLUMN " + column_definition(cell_columns()[i])).c_str(),
           path_);
    w.write_meta({{"schema_version", std::to_string(kDatabaseSchemaVersion)}});
    exec(w.db_, ("PRAGMA user_version = " + std::to_string(kDatabaseSchemaVersion)).c_str(), path_);
    t.commit();
    migrated_from_ = w.schema_version_;
    schema_version_ = kDatabaseSchemaVersion;
  }
  std::swap(db_, w.db_);
  read_only_ = false;
}

int DatabaseFile::migrate(const std::string& path) {
  DatabaseFile f = open_file(path);
  const int from = f.schema_version_;
  if (from < kDatabaseSchemaVersion) f.make_writable();
  return from;
}

void DatabaseFile::read_meta() {
  MetaValues all;
  {
    Stmt s(db_, "SELECT key, value FROM meta", path_);
    while (s.step()) all[s.text(0)] = s.text(1);
  }
  auto it = all.find("application");
  if (it == all.end() || it->second != kApplication)
    refuse(DatabaseRefused::Reason::NotCalfree, path_,
           "not a calfree database (its meta table does not name calfree); left as it is");
  auto integer = [&](const char* key) -> long long {
    auto i = all.find(key);
    if (i == all.end())
      refuse(DatabaseRefused::Reason::Damaged, path_,
             std::string("damaged database (meta lacks '") + key + "'); left as it is");
    try {
      std::size_t used = 0;
      const long long v = std::stoll(i->second, &used);
      if (used == i->second.size()) return v;
    } catch (const std::exception&) {
    }
    refuse(DatabaseRefused::Reason::Damaged, path_,
           std::string("damaged database (meta '") + key + "' = '" + i->second +
               "' is not an integer); left as it is");
  };
  schema_version_ = static_cast<int>(integer("schema_version"));
  // the rest may mean other things in a version this calfree does not know
  if (schema_version_ < kOldestMigratableSchemaVersion || schema_version_ > kDatabaseSchemaVersion)
    return;
  // checked before narrowing to int: 2^32 + 13 rows must not read as 13
  const long long rows = integer("grid_rows"), cols = integer("grid_cols");
  if (rows < 1 || cols < 1 || rows > kMaxGridCells || cols > kMaxGridCells)
    refuse(DatabaseRefused::Reason::Damaged, path_,
           "damaged database (grid " + std::to_string(rows) + " x " + std::to_string(cols) +
               "); left as it is");
  grid_.rows = static_cast<int>(rows);
  grid_.cols = static_cast<int>(cols);
  auto fp = all.find("fingerprint");
  if (fp == all.end())
    refuse(DatabaseRefused::Reason::Damaged, path_,
           "damaged database (meta lacks 'fingerprint'); left as it is");
  fingerprint_ = fp->second;
}

DatabaseFile DatabaseFile::open_existing(const std::string& path) {
  DatabaseFile f = open_file(path);
  // Checked, the file is read through a read-write connection where it may be written (it never
  // writes through it: read_only_ stays true): the last connection to close then checkpoints
  // and removes the -wal and -shm files, which a read-only one leaves behind.
  sqlite3* rw = nullptr;
  if (sqlite3_open_v2(path.c_str(), &rw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr) ==
      SQLITE_OK) {
    sqlite3_extended_result_codes(rw, 1);
    sqlite3_busy_timeout(rw, kBusyTimeoutMs);
    std::swap(f.db_, rw);
  }
  sqlite3_close_v2(rw);  // the read-only connection, or the failed read-write one
  return f;
}

DatabaseFile DatabaseFile::open(const std::string& path, GridSize grid,
                                const std::string& fingerprint) {
  // a second process may create the file between our look and our create: then open theirs
  for (int attempt = 0;; ++attempt) {
    std::error_code ec;
    const bool exists = std::filesystem::exists(std::filesystem::symlink_status(path, ec));
    if (!exists) {
      try {
        return create(path, grid, fingerprint);
      } catch (const DatabaseRefused& e) {
        if (e.reason() != DatabaseRefused::Reason::Exists || attempt > 2) throw;
        continue;
      }
    }
    DatabaseFile f = open_file(path);
    if (f.grid_.rows != grid.rows || f.grid_.cols != grid.cols)
      refuse(DatabaseRefused::Reason::Grid, path,
             "made for a " + grid_text(f.grid_) + " grid, this config uses " + grid_text(grid));
    if (f.fingerprint_ != fingerprint)
      refuse(DatabaseRefused::Reason::Fingerprint, path,
             "made with another camera/robot config: fingerprint " + f.fingerprint_ +
                 ", this config: " + fingerprint);
    f.make_writable();
    return f;
  }
}

DatabaseFile DatabaseFile::create(const std::string& path, GridSize grid,
                                  const std::string& fingerprint, const Database* initial,
                                  const MetaValues& meta) {
  if (grid.rows < 1 || grid.cols < 1)
    throw std::invalid_argument("database grid must be at least 1 x 1, not " + grid_text(grid));
  if (initial && (initial->grid().rows != grid.rows || initial->grid().cols != grid.cols))
    throw std::invalid_argument("initial database is for a " + grid_text(initial->grid()) +
                                " grid, not " + grid_text(grid));
  check_meta_keys(meta);
  if (initial)
    for (const auto& [k, c] : initial->sorted()) check_cell(k, c);
  std::error_code ec;
  if (std::filesystem::exists(std::filesystem::symlink_status(path, ec)))
    refuse(DatabaseRefused::Reason::Exists, path, "already exists; refusing to replace it");

  // build the whole file under a fresh temporary name next to the target
  std::string tmpl = path + ".tmp-XXXXXX";
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw BackendError(path + ": cannot create: " + std::strerror(errno));
  ::close(fd);
  const std::string tmp = tmpl;
  auto cleanup = [&] {
    ::unlink(tmp.c_str());
    ::unlink((tmp + "-wal").c_str());
    ::unlink((tmp + "-shm").c_str());
    ::unlink((tmp + "-journal").c_str());
  };
  try {
    sqlite3* raw = nullptr;
    const int rc =
        sqlite3_open_v2(tmp.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr);
    DatabaseFile f(tmp, raw, false);
    if (rc != SQLITE_OK) sqlite_fail(raw, rc, path, "cannot create");
    sqlite3_extended_result_codes(raw, 1);
    exec(raw, ("PRAGMA application_id = " + std::to_string(kApplicationId)).c_str(), path);
    exec(raw, ("PRAGMA user_version = " + std::to_string(kDatabaseSchemaVersion)).c_str(), path);
    exec(raw, "PRAGMA synchronous = FULL", path);
    {
      Transaction t(raw, path);
      exec(raw, schema_sql().c_str(), path);
      MetaValues all = meta;
      all["application"] = kApplication;
      all["schema_version"] = std::to_string(kDatabaseSchemaVersion);
      all["grid_rows"] = std::to_string(grid.rows);
      all["grid_cols"] = std::to_string(grid.cols);
      all["fingerprint"] = fingerprint;
      f.write_meta(all);
      if (initial) f.write_cells(initial->sorted());
      t.commit();
    }
    // WAL is a persistent mode written in the header; closing checkpoints and drops the -wal
    exec(raw, "PRAGMA journal_mode = WAL", path);
    f = DatabaseFile(std::string(), nullptr, true);  // closes the temporary file
    if (!rename_no_replace(tmp, path)) {
      cleanup();
      refuse(DatabaseRefused::Reason::Exists, path, "already exists; refusing to replace it");
    }
  } catch (...) {
    cleanup();
    throw;
  }
  sync_dir(std::filesystem::path(path).parent_path());
  DatabaseFile out = open_file(path);
  out.make_writable();
  out.created_ = true;
  return out;
}

Database DatabaseFile::load() const {
  Database db(grid_);
  const int ncols = schema_version_ > 1 ? static_cast<int>(cell_columns().size()) : kSchema1Columns;
  const std::string sql = "SELECT " + column_list(ncols) + " FROM cells ORDER BY ax, ay, bx, by";
  Stmt s(db_, sql.c_str(), path_);
  while (s.step()) {
    std::int64_t idx[4];
    for (int i = 0; i < 4; ++i) idx[i] = s.integer(i);
    Cell c;
    c.mean_mm = Vec3(s.number(4), s.number(5), s.number(6));
    c.m2 = Vec3(s.number(7), s.number(8), s.number(9));
    c.count = s.integer(10);
    c.best_J = s.number(11);
    c.updated = s.integer(12);
    if (ncols > kSchema1Columns) {
      int col = kSchema1Columns;
      c.fit_count = s.integer(col++);
      for (int i = 0; i < 4; ++i) c.fit_px[i] = s.number(col++);
      for (int i = 0; i < 3; ++i) c.fit_mm[i] = s.number(col++);
      for (int i = 0; i < 4; ++i)
        for (int j = i; j < 4; ++j) c.fit_pp(i, j) = c.fit_pp(j, i) = s.number(col++);
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 3; ++j) c.fit_pd(i, j) = s.number(col++);
    }
    bool ok = c.count >= 1 && c.count <= kMaxCellCount && c.mean_mm.allFinite() &&
              c.m2.allFinite() && (c.m2.array() >= 0).all() && std::isfinite(c.best_J) &&
              valid_fit(c);
    for (int i = 0; i < ncols; ++i) ok = ok && s.type(i) != SQLITE_NULL && s.type(i) != SQLITE_TEXT;
    for (auto v : idx) ok = ok && v >= -32768 && v <= 32767;
    if (!ok)
      refuse(DatabaseRefused::Reason::Damaged, path_,
             "damaged database (a malformed cell row for key (" + std::to_string(idx[0]) + ", " +
                 std::to_string(idx[1]) + ", " + std::to_string(idx[2]) + ", " +
                 std::to_string(idx[3]) + ")); left as it is");
    db.put(Key{static_cast<int>(idx[0]), static_cast<int>(idx[1]), static_cast<int>(idx[2]),
               static_cast<int>(idx[3])},
           c);
  }
  return db;
}

std::int64_t DatabaseFile::cell_count() const {
  Stmt s(db_, "SELECT count(*) FROM cells", path_);
  s.step();
  return s.integer(0);
}

void DatabaseFile::write_cells(const std::vector<std::pair<Key, Cell>>& cells) {
  const int n = static_cast<int>(cell_columns().size());
  std::string sql = "INSERT OR REPLACE INTO cells (" + column_list(n) + ") VALUES (";
  for (int i = 0; i < n; ++i) sql += i ? ", ?" : "?";
  Stmt ins(db_, (sql + ")").c_str(), path_);
  for (const auto& [k, c] : cells) {
    int col = 1;
    for (int v : {k.ax, k.ay, k.bx, k.by}) ins.bind(col++, std::int64_t{v});
    for (int i = 0; i < 3; ++i) ins.bind(col++, c.mean_mm[i]);
    for (int i = 0; i < 3; ++i) ins.bind(col++, c.m2[i]);
    ins.bind(col++, c.count);
    ins.bind(col++, c.best_J);
    ins.bind(col++, c.updated);
    ins.bind(col++, c.fit_count);
    for (int i = 0; i < 4; ++i) ins.bind(col++, c.fit_px[i]);
    for (int i = 0; i < 3; ++i) ins.bind(col++, c.fit_mm[i]);
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) ins.bind(col++, c.fit_pp(i, j));
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 3; ++j) ins.bind(col++, c.fit_pd(i, j));
    ins.run();
    ins.reset();
  }
}

void DatabaseFile::write_meta(const MetaValues& meta) {
  Stmt ins(db_, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", path_);
  for (const auto& [k, v] : meta) {
    ins.bind(1, k);
    ins.bind(2, v);
    ins.run();
    ins.reset();
  }
}

void DatabaseFile::commit_cells(const std::vector<std::pair<Key, Cell>>& cells,
                                const MetaValues& meta) {
  if (read_only_) throw std::logic_error(path_ + ": opened read-only; cannot commit");
  check_meta_keys(meta);
  for (const auto& [k, c] : cells) check_cell(k, c);
  Transaction t(db_, path_);
  write_cells(cells);
  write_meta(meta);
  t.commit();
}

void DatabaseFile::commit_all(const Database& db, const MetaValues& meta) {
  if (read_only_) throw std::logic_error(path_ + ": opened read-only; cannot commit");
  if (db.grid().rows != grid_.rows || db.grid().cols != grid_.cols)
    throw std::invalid_argument(path_ + ": cannot store a database of a " + grid_text(db.grid()) +
                                " grid in a file made for " + grid_text(grid_));
  check_meta_keys(meta);
  const auto cells = db.sorted();
  for (const auto& [k, c] : cells) check_cell(k, c);
  Transaction t(db_, path_);
  exec(db_, "DELETE FROM cells", path_);
  write_cells(cells);
  write_meta(meta);
  t.commit();
}

void DatabaseFile::set_meta(const std::string& key, const std::string& value) {
  commit_cells({}, {{key, value}});
}

std::optional<std::string> DatabaseFile::meta(const std::string& key) const {
  Stmt s(db_, "SELECT value FROM meta WHERE key = ?", path_);
  s.bind(1, key);
  if (!s.step()) return std::nullopt;
  return s.text(0);
}

MetaValues DatabaseFile::meta() const {
  MetaValues out;
  Stmt s(db_, "SELECT key, value FROM meta ORDER BY key", path_);
  while (s.step())
    if (!reserved(s.text(0))) out[s.text(0)] = s.text(1);
  return out;
}

void DatabaseFile::check_integrity() const {
  Stmt s(db_, "PRAGMA integrity_check", path_);
  if (s.step() && s.text(0) != "ok")
    refuse(DatabaseRefused::Reason::Damaged, path_,
           "damaged database (integrity_check: " + one_line(s.text(0)) + "); left as it is");
}

}  // namespace calfree
