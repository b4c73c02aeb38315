// Fuzz target: the database loader (learning/database_file.cpp). The input is the content of a
// database file; it is written to a fresh temporary file and opened with the real code twice:
//   1. as `calfree db stats` does: open_existing, load, stats (text and JSON), meta, CSV export,
//      integrity check;
//   2. as pretraining does: open with the grid and fingerprint the file names, load, commit a
//      batch of one cell and a meta value (the file is a throwaway copy).
// Handled: success, or DatabaseRefused (the file does not fit: the program exits 2 with one
// line). Anything else is a finding: a crash, a sanitizer report, a hang, or another exception,
// e.g. BackendError, which the header reserves for failures of the machine (permissions, disk),
// not for what a file holds.
#include <calfree/learning/database_file.hpp>
#include <calfree/learning/database_tools.hpp>

#include <unistd.h>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

// One folder per process, removed at exit. /dev/shm when there is one: the pretraining path
// commits with synchronous = FULL, and fsync on a disk would dominate the run time.
const fs::path& scratch() {
  static const fs::path dir = [] {
    fs::path base = fs::temp_directory_path();
    if (!std::getenv("TMPDIR") && fs::is_directory("/dev/shm")) base = "/dev/shm";
    std::string tmpl = (base / "calfree-dbfuzz-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) {
      std::perror("database_file_fuzzer: mkdtemp");
      std::abort();
    }
    std::atexit([] { fs::remove_all(scratch()); });
    return fs::path(tmpl);
  }();
  return dir;
}

void clear(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) ::unlink((path + suffix).c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace calfree;
  const std::string path = (scratch() / "fuzz.db").string();
  clear(path);
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
  } else {
    std::abort();
  }

  GridSize grid;
  std::string fingerprint;
  bool opened = false;
  try {
    const DatabaseFile file = DatabaseFile::open_existing(path);
    grid = file.grid();
    fingerprint = file.fingerprint();
    opened = true;
    const Database db = file.load();
    const DatabaseStats stats = database_stats(file);
    // as `calfree db stats --json` prints it (print_json, engine/cli/common.cpp): bytes that are
    // not UTF-8 become U+FFFD
    (void)to_json(stats).dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
    (void)to_text(stats);
    (void)file.meta();
    (void)file.cell_count();
    std::ostringstream csv;
    write_csv(db, csv);
    (void)cells_json(db).dump();
    file.check_integrity();
  } catch (const DatabaseRefused&) {
  }

  if (opened) {
    try {
      DatabaseFile file = DatabaseFile::open(path, grid, fingerprint);
      Database db = file.load();
      Cell cell;
      cell.mean_mm = Vec3(1, 2, 3);
      cell.count = 1;
      file.commit_cells({{Key{0, 0, 0, 0}, cell}}, {{"episodes_done", "1"}});
      db.merge(file.load());
    } catch (const DatabaseRefused&) {
    }
  }
  clear(path);
  return 0;
}
