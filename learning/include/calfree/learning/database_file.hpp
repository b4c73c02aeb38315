// DatabaseFile: the database on disk, an SQLite file (WAL mode).
//
// Layout (schema version 2):
//   meta(key TEXT PRIMARY KEY, value TEXT)   application = "calfree", schema_version, grid_rows,
//                                            grid_cols, fingerprint, plus free keys the engine
//                                            sets (e.g. "episodes_done", "run_seed")
//   cells(ax, ay, bx, by, dx, dy, dz, m2x, m2y, m2z, count, best_j, updated,
//         fit_count, p0..p3, f0..f2, pp00..pp33 (upper triangle), pd00..pd32)
//                                            one row per filled cell, primary key (ax, ay, bx, by);
//                                            fit_* are Cell's affine-model statistics
//
// Versions: schema 1 (calfree before the affine answers: no fit_* columns) is read as it is (its
// cells answer with their mean) and migrated in place, in one transaction, by the first open()
// for writing or by migrate(); migrated_from() then says so. A newer schema is refused.
// and PRAGMA application_id = 0x43464442 ("CFDB"), so the file says what it is in its header.
//
// Safety rules:
// - A file that is not a calfree database, is damaged, has another schema version, another grid
//   or another fingerprint is refused with DatabaseRefused (one line: path, what, which) and is
//   never written to.
// - A new file appears atomically: it is built under a temporary name and renamed into place
//   without replacing anything, so a path is either absent or a complete database.
// - Every commit is one transaction (synchronous = FULL): a process killed at any moment leaves a
//   file that opens and holds every batch committed before the kill, and no part of a later one.
//
// Writers: one at a time. open(), create() and migrate() take an exclusive flock(2) on the file
// for as long as the DatabaseFile lives; a second writer (another process, or a second
// DatabaseFile in this one) is refused at once with DatabaseRefused(Busy) naming the holder's
// pid and command line. The kernel drops the lock when the holder exits, however it exits
// (SIGKILL included), so there is never a stale lock to clear. Chosen over merging concurrent
// commits: the resume state (episodes_done, run_seed) stays one run's, and two runs on one
// file are a mistake to report, not to paper over.
// Readers (open_existing) take no lock and work during a run: each read sees the batches
// committed before it, never part of one (WAL). A reader closing last removes the -wal and
// -shm files, as a writer does.
//
// Thread rules: one DatabaseFile is used by one thread at a time.
#pragma once

#include <calfree/database.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

struct sqlite3;

namespace calfree {

inline constexpr int kDatabaseSchemaVersion = 2;
inline constexpr int kOldestMigratableSchemaVersion = 1;

// Free-form meta values stored beside the cells, written in the same transaction as a batch.
using MetaValues = std::map<std::string, std::string>;

// The file was not opened (or not created) because it does not fit; nothing was written.
class DatabaseRefused : public std::runtime_error {
 public:
  enum class Reason {
    Missing,        // open_existing: no such file
    Exists,         // create: the path is taken
    NotCalfree,     // not an SQLite file, or SQLite without calfree's meta
    Damaged,        // SQLite reports corruption (quick_check / integrity_check, malformed rows)
    SchemaVersion,  // written by a calfree with another schema version
    Grid,           // made for another grid size
    Fingerprint,    // made with another camera/robot config
    Busy            // open() for writing: another process is writing the file
  };
  DatabaseRefused(Reason reason, const std::string& message)
      : std::runtime_error(message), reason_(reason) {}
  Reason reason() const { return reason_; }

 private:
  Reason reason_;
};
const char* to_string(DatabaseRefused::Reason reason);

class DatabaseFile {
 public:
  // Opens `path` for reading and writing, creating it when it does not exist. An existing file
  // must be a calfree database of schema kDatabaseSchemaVersion made for `grid` with
  // `fingerprint` (the engine's digest of the camera and robot config); otherwise
  // DatabaseRefused; a file another writer holds: DatabaseRefused(Busy). Other failures
  // (permissions, disk) throw BackendError.
  static DatabaseFile open(const std::string& path, GridSize grid, const std::string& fingerprint);
  // Migrates an existing file to kDatabaseSchemaVersion in place (one transaction; nothing
  // happens to a file already there). Returns the version it had. Refusals as for open_existing.
  static int migrate(const std::string& path);
  // Opens an existing calfree database read-only (stats, export, merge input), whatever its grid
  // and fingerprint. Missing -> DatabaseRefused(Missing).
  static DatabaseFile open_existing(const std::string& path);
  // Creates a new database holding `initial` (may be null) and `meta`, atomically: the path
  // appears complete or not at all. Refuses a taken path (DatabaseRefused(Exists)).
  static DatabaseFile create(const std::string& path, GridSize grid, const std::string& fingerprint,
                             const Database* initial = nullptr, const MetaValues& meta = {});

  DatabaseFile(DatabaseFile&& other) noexcept;
  DatabaseFile& operator=(DatabaseFile&& other) noexcept;
  DatabaseFile(const DatabaseFile&) = delete;
  DatabaseFile& operator=(const DatabaseFile&) = delete;
  ~DatabaseFile();

  const std::string& path() const { return path_; }
  bool read_only() const { return read_only_; }
  bool created() const { return created_; }  // this open() made the file
  int schema_version() const { return schema_version_; }
  // The schema version this open() migrated the file from (0: no migration).
  int migrated_from() const { return migrated_from_; }
  GridSize grid() const { return grid_; }
  const std::string& fingerprint() const { return fingerprint_; }

  // Every stored cell, as an in-memory table. Malformed rows -> DatabaseRefused(Damaged).
  Database load() const;
  std::int64_t cell_count() const;

  // One transaction: inserts or replaces `cells` and sets `meta`. Throws std::logic_error on a
  // read-only file, std::invalid_argument for a reserved meta key (application, schema_version,
  // grid_rows, grid_cols, fingerprint) or a cell with a count outside [1, 2^40].
  void commit_cells(const std::vector<std::pair<Key, Cell>>& cells, const MetaValues& meta = {});
  // One transaction: the file then holds exactly the cells of `db` (same grid required) and the
  // given meta values on top of the stored ones.
  void commit_all(const Database& db, const MetaValues& meta = {});
  // One transaction setting one meta value.
  void set_meta(const std::string& key, const std::string& value);

  std::optional<std::string> meta(const std::string& key) const;
  // The free meta values (without the reserved ones).
  MetaValues meta() const;

  // PRAGMA integrity_check over the whole file (quick_check runs at every open). Throws
  // DatabaseRefused(Damaged) with SQLite's first complaint.
  void check_integrity() const;

 private:
  DatabaseFile(std::string path, sqlite3* db, bool read_only);
  static DatabaseFile connect(const std::string& path, bool read_only);
  static DatabaseFile open_file(const std::string& path);
  void lock_for_writing();
  void make_writable();
  void read_meta();
  void write_cells(const std::vector<std::pair<Key, Cell>>& cells);
  void write_meta(const MetaValues& meta);

  std::string path_;
  sqlite3* db_ = nullptr;
  int lock_fd_ = -1;  // the writer's flock (writers only)
  bool read_only_ = true;
  bool created_ = false;
  int schema_version_ = 0;
  int migrated_from_ = 0;
  GridSize grid_;
  std::string fingerprint_;
};

}  // namespace calfree
