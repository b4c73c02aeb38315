// Writes the generated part of the seed corpora (docs/fuzzing.md) with the real code:
//   <out>/serial_frame_fuzzer/   every message type as encode() makes it, streams of several
//                                frames, a bad CRC before a good frame, garbage, a cut frame
//   <out>/database_file_fuzzer/  a small database made by DatabaseFile::create, an empty one,
//                                truncated and damaged copies, other schema/grid/application
//                                (named *.sqlite: the repository ignores *.db)
// Usage: fuzz_make_corpus fuzz/corpus   (the config seeds are files written by hand)
#include <calfree/learning/database_file.hpp>
#include <calfree/serial/protocol.hpp>

#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace calfree;
using namespace calfree::serial;
using Bytes = std::vector<std::uint8_t>;

namespace {

void write(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}
std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// a serial seed: byte 0 is the read size (see serial_frame_fuzzer.cpp), the rest the stream
void frames(const fs::path& dir, const std::string& name, std::uint8_t chunk,
            const std::vector<Frame>& fs_) {
  std::string s(1, static_cast<char>(chunk));
  for (const auto& f : fs_) {
    const Bytes b = encode(f);
    s.append(b.begin(), b.end());
  }
  write(dir / (name + ".bin"), s);
}

void serial_seeds(const fs::path& dir) {
  fs::create_directories(dir);
  const Vec3 tip(750.25, -12.5, 600.0);
  DonePayload done{tip, tip, DoneResult::Clamped};
  PositionPayload pos{tip, true, false, {0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7}};
  StatusPayload status{9, CommandState::Finished, false, false, make_frame(MsgType::Done, 9, done)};
  frames(dir, "hello", 31, {make_frame(MsgType::Hello, 1, HelloPayload{})});
  frames(dir, "hello_ack", 31,
         {make_frame(MsgType::HelloAck, 1, HelloAckPayload{kProtocolVersion, 7, "calfree twin"})});
  frames(dir, "move_rel", 31, {make_frame(MsgType::MoveRel, 2, MovePayload{Vec3(10, 0, -5)})});
  frames(dir, "move_abs_stream", 31,
         {make_frame(MsgType::MoveAbs, 3, MovePayload{tip, MoveMode::Stream})});
  frames(dir, "get_position", 31, {make_frame(MsgType::GetPosition, 4)});
  frames(dir, "get_status", 31, {make_frame(MsgType::GetStatus, 5, StatusQuery{2})});
  frames(dir, "stop_home", 31, {make_frame(MsgType::Stop, 6), make_frame(MsgType::Home, 7)});
  frames(dir, "done", 31, {make_frame(MsgType::Done, 2, done)});
  frames(dir, "error", 31,
         {make_frame(MsgType::Error, 2, ErrorPayload{ErrorCode::Unreachable, tip, "no IK"})});
  frames(dir, "busy", 31, {make_frame(MsgType::Busy, 2)});
  frames(dir, "fault", 31,
         {make_frame(MsgType::Fault, 2, FaultPayload{FaultCode::Emergency, tip, "e-stop"})});
  frames(dir, "position", 31, {make_frame(MsgType::Position, 4, pos)});
  frames(dir, "status_finished", 31, {make_frame(MsgType::Status, 5, status)});
  frames(dir, "status_in_progress", 31,
         {make_frame(MsgType::Status, 5,
                     StatusPayload{9, CommandState::InProgress, true, false, std::nullopt})});
  // a session as the driver sees it, delivered one byte at a time and in 7-byte reads
  const std::vector<Frame> session = {
      make_frame(MsgType::HelloAck, 1, HelloAckPayload{kProtocolVersion, 7, "pa10"}),
      make_frame(MsgType::Busy, 2), make_frame(MsgType::Done, 2, done),
      make_frame(MsgType::Position, 3, pos)};
  frames(dir, "session_bytewise", 0, session);
  frames(dir, "session_7", 6, session);

  // damaged streams: garbage around frames, a bad CRC right before a good frame, an oversized
  // length byte, a frame cut short
  Bytes good = encode(make_frame(MsgType::Done, 2, done));
  Bytes bad = good;
  bad[7] ^= 0x40;
  std::string s(1, static_cast<char>(12));
  s += "noise";
  s.append(bad.begin(), bad.end());
  s.append(good.begin(), good.end());
  s += std::string{'\xa5', '\x7f', '\x00'};
  s.append(good.begin(), good.end());
  s.append(good.begin(), good.begin() + 9);
  write(dir / "damaged_stream.bin", s);
}

Database small_db() {
  Database db(GridSize{13, 20});
  const Key keys[] = {{0, 0, 0, 0}, {1, -2, 1, -2}, {-3, 4, -3, 5}, {12, -19, 11, -18}};
  std::int64_t stamp = 0;
  for (const Key& k : keys)
    for (int i = 0; i < 3; ++i)
      db.add(Sample{k, Vec3(10.0 * k.ax + i, -5.0 * k.ay, 2.5 * i), 0.5 + i}, ++stamp);
  return db;
}

void sql(const fs::path& p, const char* statement) {
  sqlite3* db = nullptr;
  if (sqlite3_open(p.c_str(), &db) != SQLITE_OK ||
      sqlite3_exec(db, statement, nullptr, nullptr, nullptr) != SQLITE_OK) {
    std::fprintf(stderr, "%s: %s\n", p.c_str(), sqlite3_errmsg(db));
    std::exit(1);
  }
  sqlite3_exec(db, "PRAGMA journal_mode = DELETE", nullptr, nullptr, nullptr);
  sqlite3_close(db);
}

void database_seeds(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path tmp = fs::temp_directory_path() / "calfree-make-corpus";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string fp = "cameras-0123456789abcdef";
  auto made = [&](const std::string& name, const Database* db) {
    const fs::path p = tmp / name;
    DatabaseFile::create(p.string(), GridSize{13, 20}, fp, db, {{"episodes_done", "12"}});
    return p;
  };
  const Database db = small_db();
  const fs::path valid = made("valid.db", &db);
  const std::string bytes = read(valid);
  write(dir / "valid.sqlite", bytes);
  write(dir / "empty_cells.sqlite", read(made("empty.db", nullptr)));
  write(dir / "truncated_header.sqlite", bytes.substr(0, 100));
  write(dir / "truncated_page1.sqlite", bytes.substr(0, 4096));
  write(dir / "truncated_last_page.sqlite", bytes.substr(0, bytes.size() - 2048));
  std::string flipped = bytes;
  for (std::size_t i = bytes.size() - 4096; i < bytes.size(); i += 512) flipped[i] ^= 0x5a;
  write(dir / "damaged_last_page.sqlite", flipped);
  // other content of the meta table, written with SQLite directly
  const std::pair<const char*, const char*> edits[] = {
      {"schema3.db", "UPDATE meta SET value = '3' WHERE key = 'schema_version'"},
      {"grid0.db", "UPDATE meta SET value = '0' WHERE key = 'grid_rows'"},
      {"no_fingerprint.db", "DELETE FROM meta WHERE key = 'fingerprint'"},
      {"bad_cell.db", "UPDATE cells SET count = 0, dx = 'text' WHERE ax = 1"},
      {"other_app.db", "UPDATE meta SET value = 'other' WHERE key = 'application'"},
      // values at and past the limits of the types behind them
      {"grid_huge.db", "UPDATE meta SET value = '100000' WHERE key IN ('grid_rows', 'grid_cols')"},
      {"grid_wraps_int.db", "UPDATE meta SET value = '4294967309' WHERE key = 'grid_rows'"},
      {"count_max.db", "UPDATE cells SET count = 9223372036854775807 WHERE ax = 1"},
      {"count_2e62.db", "UPDATE cells SET count = 4611686018427387904"}};
  for (const auto& [name, statement] : edits) {
    const fs::path p = tmp / name;
    fs::copy_file(valid, p);
    sql(p, statement);
    write(dir / (fs::path(name).stem().string() + ".sqlite"), read(p));
  }
  fs::remove_all(tmp);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR (e.g. fuzz/corpus)\n", argv[0]);
    return 2;
  }
  const fs::path out = argv[1];
  serial_seeds(out / "serial_frame_fuzzer");
  database_seeds(out / "database_file_fuzzer");
  std::printf("seeds written under %s\n", out.c_str());
  return 0;
}
