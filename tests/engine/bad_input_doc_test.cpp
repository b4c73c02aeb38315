// docs/bad-input.md cannot drift from the tests: every row names a test, and every named test
// is one that the build's test programs list (--gtest_list_tests), parameterised names included.
#include <support/process.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  const auto b = s.find_last_not_of(" \t");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// The cells of a table row ("| a | b |" -> {"a", "b"}). Cells hold no '|' (the table's rule).
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  for (std::size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '|') {
      out.push_back(trim(cell));
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  return out;
}

// Full names of the GoogleTests of every test program in `dir` (files named *_test).
std::set<std::string> listed_tests(const fs::path& dir, std::vector<std::string>& programs) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string file = e.path().filename().string();
    if (!e.is_regular_file() || file.size() < 5 || file.substr(file.size() - 5) != "_test")
      continue;
    const auto r = calfree::test::run_for({e.path().string(), "--gtest_list_tests"},
                                          fs::temp_directory_path(), 60);
    EXPECT_EQ(r.status, 0) << file << ": " << r.err;
    programs.push_back(file);
    std::istringstream in(r.out);
    std::string line, suite;
    while (std::getline(in, line)) {
      if (line.empty() || line.rfind("Running main()", 0) == 0) continue;
      const std::string word = line.substr(0, line.find_first_of(" #", line[0] == ' ' ? 2 : 0));
      if (line[0] != ' ')
        suite = trim(line.substr(0, line.find('#')));  // "Suite." or "Prefix/Suite."
      else
        names.insert(suite + trim(word));
    }
  }
  return names;
}

TEST(Docs, BadInputTableNamesRealTests) {
  const std::string doc = calfree::test::read_text(CALFREE_DOCS "/bad-input.md");
  ASSERT_FALSE(doc.empty()) << "cannot read " CALFREE_DOCS "/bad-input.md";
  std::vector<std::string> programs;
  const std::set<std::string> tests = listed_tests(TEST_BIN_DIR, programs);
  ASSERT_GT(tests.size(), 100u) << "too few tests listed in " TEST_BIN_DIR;

  // (scene, camera image: what the cameras cannot see, and the message naming it)
  const std::set<std::string> kinds = {"config",        "plugin",       "database", "serial bytes",
                                       "camera source", "camera image", "scene",    "arguments"};
  std::set<std::string> seen_kinds;
  std::istringstream in(doc);
  std::string line;
  int rows = 0;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.rfind("|", 0) != 0) continue;
    const auto c = cells(line);
    if (header) {  // the header and its separator row
      if (c.size() == 4 && c[0] == "input kind") continue;
      if (line.rfind("|---", 0) == 0) {
        header = false;
        continue;
      }
    }
    ++rows;
    ASSERT_EQ(c.size(), 4u) << "a row needs 4 cells: " << line;
    EXPECT_TRUE(kinds.count(c[0])) << "unknown input kind '" << c[0] << "': " << line;
    seen_kinds.insert(c[0]);
    EXPECT_FALSE(c[1].empty()) << line;
    EXPECT_FALSE(c[2].empty()) << line;
    // the test: one GoogleTest full name in backticks
    ASSERT_TRUE(c[3].size() > 2 && c[3].front() == '`' && c[3].back() == '`') << line;
    const std::string name = c[3].substr(1, c[3].size() - 2);
    EXPECT_TRUE(tests.count(name))
        << "docs/bad-input.md names '" << name << "', which none of the test programs lists";
  }
  EXPECT_GE(rows, 50);
  EXPECT_EQ(seen_kinds, kinds) << "every input kind has rows";
  RecordProperty("rows", rows);
  RecordProperty("programs", static_cast<int>(programs.size()));
}

}  // namespace
