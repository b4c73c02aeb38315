// The database's hot paths: exact lookups and neighbour search (the real-time mode asks once per
// camera frame), sample merges, and SQLite batch commits (pretraining commits one per batch).
#include <calfree/learning/database_file.hpp>

#include <benchmark/benchmark.h>

#include <unistd.h>
#include <filesystem>
#include <random>

namespace calfree {
namespace {

Database filled(int cells) {
  Database db;
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> idx(-10, 10);
  for (int i = 0; db.size() < static_cast<std::size_t>(cells); ++i)
    db.add(Sample{Key{idx(rng), idx(rng), idx(rng), idx(rng)}, Vec3(1, 2, 3), 1}, i);
  return db;
}

std::vector<Key> queries() {
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<int> idx(-10, 10);
  std::vector<Key> q(1024);
  for (Key& k : q) k = Key{idx(rng), idx(rng), idx(rng), idx(rng)};
  return q;
}

void BM_Find(benchmark::State& state) {
  const Database db = filled(static_cast<int>(state.range(0)));
  const auto q = queries();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(db.find(q[i++ & 1023]));
}
BENCHMARK(BM_Find)->Arg(1000)->Arg(100000);

void BM_Nearest(benchmark::State& state) {
  const Database db = filled(static_cast<int>(state.range(0)));
  const auto q = queries();
  const int window = static_cast<int>(state.range(1));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(db.nearest(q[i++ & 1023], window));
}
BENCHMARK(BM_Nearest)->Args({1000, 1})->Args({1000, 2})->Args({1000, 3})->Args({100000, 2});

void BM_Add(benchmark::State& state) {
  Database db = filled(1000);
  const auto q = queries();
  std::size_t i = 0;
  for (auto _ : state) db.add(Sample{q[i++ & 1023], Vec3(1, 1, 1), 2}, 1);
}
BENCHMARK(BM_Add);

void BM_CommitBatch(benchmark::State& state) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("calfree-bench-" + std::to_string(::getpid()) + ".db"))
                               .string();
  std::filesystem::remove(path);
  DatabaseFile f = DatabaseFile::open(path, GridSize{}, "bench");
  const auto cells = filled(static_cast<int>(state.range(0))).sorted();
  std::int64_t n = 0;
  for (auto _ : state) f.commit_cells(cells, {{"episodes_done", std::to_string(++n)}});
  state.SetItemsProcessed(state.iterations() * state.range(0));
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
}
BENCHMARK(BM_CommitBatch)->Arg(1)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace calfree

BENCHMARK_MAIN();
