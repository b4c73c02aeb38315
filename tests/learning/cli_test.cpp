// calfree reach and calfree db end to end, through the built program with the embedded default
// config (mock robot, projected vision, neighbour_spsa).
#include <support/process.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using calfree::test::read_text;
using calfree::test::run;

const std::string kBin = CALFREE_BIN;

// The reaches below set the learners' stop_J of 50 px: the embedded default's 35 px (chosen for
// tracking) leaves about half the cold reaches from home unconverged after 100 iterations.

// every test in a folder of its own
class CliTest : public calfree::test::TempDirTest {
 protected:
  // One reach that learns into `db`; a lenient fixed stop_J keeps it short.
  static int learn(const std::string& target, const std::string& db) {
    return run(kBin + " reach --target " + target +
               " --set learner.stop_J=50 --set learner.stop_ball=0 --db " + db)
        .status;
  }
};

TEST_F(CliTest, ReachLearnsThenHitsAndPrintsExactlyTheEpisodeFields) {
  const std::string db = path("r.db");
  auto r = run(
      kBin + " reach --target 700,50,650 --set learner.stop_J=50 --set learner.stop_ball=0 --db " +
      db + " --json --trace " + path("t.csv"));
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  auto j = nlohmann::json::parse(r.out);
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"pattern", "moves", "observations", "final_J", "success",
                                         "deviation_mm", "tip_error_mm", "message", "truth"}));
  EXPECT_EQ(j["message"], "");
  EXPECT_EQ(j["truth"], "simulation");
  EXPECT_EQ(j["pattern"], "cold");
  EXPECT_EQ(j["success"], true);
  EXPECT_GT(j["moves"].get<int>(), 2);
  EXPECT_LT(j["final_J"].get<double>(), 50);
  EXPECT_EQ(j["deviation_mm"].size(), 3u);
  // the trace: a header and one row per observation
  const std::string trace = read_text(path("t.csv"));
  EXPECT_EQ(
      trace.rfind(
          "index,time_s,action,complete,tip_x_mm,tip_y_mm,tip_z_mm,J_px,ax,ay,bx,by,ball_r_px\n",
          0),
      0u);
  EXPECT_EQ(static_cast<int>(std::count(trace.begin(), trace.end(), '\n')),
            j["observations"].get<int>() + 1);
  EXPECT_NE(trace.find("\n0,"), std::string::npos);
  EXPECT_NE(trace.find(",start,1,"), std::string::npos) << trace.substr(0, 300);

  // the same target again: the database knows it
  r = run(kBin +
          " reach --target 700,50,650 --set learner.stop_J=50 --set learner.stop_ball=0 --db " +
          db + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["pattern"], "hit");
  EXPECT_EQ(j["success"], true);
  // and the real-time mode, which learns nothing
  const std::string before = read_text(db);
  r = run(kBin +
          " reach --target 700,50,650 --set learner.plugin=database_only --set learner.stop_J=50" +
          " --set learner.stop_ball=0 --db " + db + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["pattern"], "hit");
  EXPECT_EQ(read_text(db), before);

  // a target out of view: no move, exit 1, a reason
  r = run(kBin + " reach --target 300,0,600 --db " + db);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("at the start"), std::string::npos) << r.out;
}

TEST_F(CliTest, DbStatsExportAndMerge) {
  const std::string a = path("a.db"), b = path("b.db");
  ASSERT_EQ(learn("700,50,650", a), 0);
  ASSERT_EQ(learn("760,-40,600", b), 0);

  auto r = run(kBin + " db stats " + a + " --json --check");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_GT(s["cells"].get<int>(), 1);
  EXPECT_GE(s["samples"].get<int>(), s["cells"].get<int>());
  EXPECT_EQ(s["key_space"], 260 * 260);
  EXPECT_EQ(s["meta"]["reach_episodes"], "1");
  r = run(kBin + " db stats " + a);
  EXPECT_NE(r.out.find("grid         13 x 20"), std::string::npos) << r.out;

  // export: stable text, one row per cell; JSON the same rows
  r = run(kBin + " db export " + a + " --csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(static_cast<int>(std::count(r.out.begin(), r.out.end(), '\n')),
            s["cells"].get<int>() + 1);
  ASSERT_EQ(run(kBin + " db export " + a + " -o " + path("a.csv")).status, 0);
  EXPECT_EQ(read_text(path("a.csv")), r.out);
  r = run(kBin + " db export " + a + " --json");
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), s["cells"].get<std::size_t>());

  // merge: a new file; never over an existing one
  r = run(kBin + " db merge " + a + " " + b + " -o " + path("m.db") + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto m = nlohmann::json::parse(r.out);
  // against what the two inputs hold, read on their own: the union of their keys (the first
  // four columns of the export) and the sum of their samples
  auto keys = [&](const std::string& db) {
    std::set<std::string> out;
    std::istringstream rows(run(kBin + " db export " + db + " --csv").out);
    std::string row;
    std::getline(rows, row);  // header
    while (std::getline(rows, row)) {
      std::size_t end = 0;
      for (int comma = 0; comma < 4; ++comma) end = row.find(',', end) + 1;
      out.insert(row.substr(0, end));
    }
    return out;
  };
  std::set<std::string> both = keys(a);
  const std::set<std::string> of_b = keys(b);
  both.insert(of_b.begin(), of_b.end());
  EXPECT_EQ(m["cells"].get<std::size_t>(), both.size());
  const auto merged =
      nlohmann::json::parse(run(kBin + " db stats " + path("m.db") + " --json").out);
  const auto sb = nlohmann::json::parse(run(kBin + " db stats " + b + " --json").out);
  EXPECT_EQ(merged["cells"].get<std::size_t>(), both.size());
  EXPECT_EQ(merged["samples"].get<long long>(),
            s["samples"].get<long long>() + sb["samples"].get<long long>());
  EXPECT_EQ(keys(path("m.db")), both);
  r = run(kBin + " db merge " + a + " " + b + " -o " + a);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("already exists"), std::string::npos) << r.err;
}

// Found by fuzz/database_file_fuzzer: a file name (or a meta value) that is not UTF-8 made every
// --json output abort with nlohmann's type_error (exit 1). Such bytes now print as U+FFFD.
TEST_F(CliTest, DbJsonPrintsFileNamesThatAreNotUtf8) {
  const std::string a = path("a.db"), b = path("b.db"), m = path("caf\xC4.db");
  // any two databases do; a lenient stop_J keeps the reaches short
  ASSERT_EQ(learn("700,50,650", a), 0);
  ASSERT_EQ(learn("760,-40,600", b), 0);
  auto r = run(kBin + " db merge " + a + " " + b + " -o '" + m + "' --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(nlohmann::json::parse(r.out)["out"].get<std::string>().find("caf\xEF\xBF\xBD.db"),
            std::string::npos);
  r = run(kBin + " db stats '" + m + "' --json");  // meta merged_from names the file too
  ASSERT_EQ(r.status, 0) << r.err;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_GT(s["cells"].get<int>(), 1);
  EXPECT_NE(s["path"].get<std::string>().find("\xEF\xBF\xBD"), std::string::npos);
}

TEST_F(CliTest, RefusedFilesExitWith2AndStayAsTheyAre) {
  { std::ofstream(path("text.db")) << "not a database\n"; }
  for (const std::string cmd : {" db stats ", " db export "}) {
    const auto r = run(kBin + cmd + path("text.db"));
    EXPECT_EQ(r.status, 2) << cmd;
    EXPECT_NE(r.err.find("not a calfree database"), std::string::npos) << r.err;
  }
  auto r = run(
      kBin + " reach --target 700,50,650 --set learner.stop_J=50 --set learner.stop_ball=0 --db " +
      path("text.db"));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(read_text(path("text.db")), "not a database\n");
  r = run(kBin + " db stats " + path("none.db"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no such database file"), std::string::npos) << r.err;
  // a database of another grid
  ASSERT_EQ(
      run(kBin +
          " reach --target 700,50,650 --set learner.stop_J=50 --set learner.stop_ball=0 --db " +
          path("g.db"))
          .status,
      0);
  r = run(kBin +
          " reach --target 700,50,650 --set learner.stop_J=50 --set learner.stop_ball=0 --db " +
          path("g.db") + " --set cameras.grid.rows=10");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("made for a 13 x 20 grid, this config uses 10 x 20"), std::string::npos)
      << r.err;
}

}  // namespace
