// Replays a fuzz target's seed corpus and its kept crash inputs (fuzz/regressions/<target>/)
// through the target's LLVMFuzzerTestOneInput, compiled in from fuzz/<target>.cpp. An input
// passes when the call returns: a crash, a sanitizer report (in a sanitizer build), an abort on a
// broken invariant or an unexpected exception fails the test. The name of each input goes to
// stdout first, so a crash's output names its input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> inputs(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string().front() != '.') out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Returns how many inputs were replayed.
std::size_t replay(const fs::path& dir) {
  std::size_t n = 0;
  for (const fs::path& p : inputs(dir)) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
    std::cout << FUZZ_TARGET << ": replaying " << p.filename().string() << " (" << bytes.size()
              << " bytes)" << std::endl;
    EXPECT_NO_THROW(
        LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()))
        << p;
    ++n;
  }
  return n;
}

TEST(FuzzReplay, SeedCorpus) {
  // the corpus is committed: an empty folder means the path is wrong, not that all is well
  EXPECT_GT(replay(FUZZ_CORPUS), 0u) << "no seeds in " << FUZZ_CORPUS;
}

TEST(FuzzReplay, Regressions) {
  // every crash a fuzzer found, kept after its fix, and hand-made edge inputs; committed for
  // every target, so an empty or missing folder means the path is wrong
  ASSERT_TRUE(fs::is_directory(FUZZ_REGRESSIONS)) << "no folder " << FUZZ_REGRESSIONS;
  const std::size_t n = replay(FUZZ_REGRESSIONS);
  EXPECT_GT(n, 0u) << "no regression inputs in " << FUZZ_REGRESSIONS;
  RecordProperty("inputs", static_cast<int>(n));
}

}  // namespace
