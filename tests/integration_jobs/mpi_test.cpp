// `calfree pretrain --mpi` under a real mpirun (Open MPI) with the real plugins: the database of
// any rank count and thread count is the one process's, rank 0 alone prints, a failing or killed
// rank ends the run with every committed batch kept, and --resume continues with any rank count.
// Two ranks on this machine's two cores (oversubscribed where they run two threads each).
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

using calfree::test::run;
using calfree::test::write_file;
using ::testing::HasSubstr;

namespace {

const std::string kBin = CALFREE_BIN;
const std::filesystem::path kDir = std::filesystem::path(TEST_TMP) / "mpi";

// mpirun with the options this machine needs: root (CI runs as root), more processes than cores
// allowed, shared memory between the local ranks only
std::vector<std::string> mpirun(int ranks) {
  std::vector<std::string> argv = {MPIEXEC, "-np", std::to_string(ranks), "--oversubscribe",
                                   "--mca", "btl", "self,vader"};
  if (::geteuid() == 0) argv.insert(argv.begin() + 1, "--allow-run-as-root");
  return argv;
}

// The process of `rank` among mpirun's children (its environment says which).
pid_t rank_pid(pid_t launcher, int rank) {
  const std::string wanted = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank) + '\0';
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    std::ifstream stat(e.path() / "stat");
    std::string pid, comm, state;
    long long ppid = 0;
    if (!(stat >> pid >> comm >> state >> ppid) || ppid != launcher) continue;
    std::ifstream env(e.path() / "environ");
    const std::string all((std::istreambuf_iterator<char>(env)), std::istreambuf_iterator<char>());
    if (all.find(wanted) != std::string::npos) return static_cast<pid_t>(std::stol(pid));
  }
  return 0;
}

std::string line(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) s += (s.empty() ? "" : " ") + a;
  return s;
}

class Mpi : public ::testing::Test {
 protected:
  void SetUp() override {
#ifndef CALFREE_HAVE_MPI
    GTEST_SKIP() << "built without MPI";
#endif
    // a folder per test: ctest runs two at a time, and a config rewritten by one test's SetUp
    // while the other's ranks read it could be read empty
    dir_ = kDir / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::create_directories(dir_);
    cfg_ = write_file(dir_ / "pa10.yaml", "include: " + std::string(CALFREE_CONFIGS) +
                                              "/sim.yaml\n"
                                              "pretrain: {batch: 25}\n");
  }
  std::string db(const std::string& name) {
    const auto p = (dir_ / name).string();
    for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p + ext);
    return p;
  }
  std::string pretrain(const std::string& path, const std::string& args,
                       const std::string& before = "") {
    return kBin + before + " pretrain -c " + cfg_ + " --no-report --db " + path + " " + args;
  }
  std::string export_csv(const std::string& path) {
    const auto r = run(kBin + " db export " + path + " --csv");
    EXPECT_EQ(r.status, 0) << r.err;
    return r.out;
  }
  long long episodes_done(const std::string& path) {
    const auto s = run(kBin + " db stats " + path + " --json");
    EXPECT_EQ(s.status, 0) << s.err;
    return std::stoll(nlohmann::json::parse(s.out)["meta"]["episodes_done"].get<std::string>());
  }
  std::filesystem::path dir_;
  std::string cfg_;
};

TEST_F(Mpi, AnyRanksAndThreadsGiveTheDatabaseOfOneProcess) {
  const auto one = db("one.db");
  ASSERT_EQ(run(pretrain(one, "-n 300 -t 2")).status, 0);
  const std::string expected = export_csv(one);
  EXPECT_GT(expected.size(), 5000u);
  for (const char* threads : {"1", "2"}) {
    const auto path = db(std::string("ranks2_t") + threads + ".db");
    const auto r = run(
        line(mpirun(2)) + " " + pretrain(path, std::string("--mpi --json -n 300 -t ") + threads),
        120);
    ASSERT_EQ(r.status, 0) << r.err;
    // one JSON document: rank 0's alone
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["ranks"], 2);
    EXPECT_EQ(j["episodes"], 300);
    EXPECT_GT(j["bytes_to_rank0"].get<std::int64_t>(), 0);
    // where the time went: the episodes of both ranks' workers fit in their batch time
    const auto& t = j["time_s"];
    const double episodes = t["episodes"], batches = t["batches"];
    EXPECT_GT(episodes, 0);
    EXPECT_LE(episodes, 2 * std::stoi(threads) * batches * 1.05 + 0.05);
    EXPECT_GE(t["between_batches"].get<double>(), 0);
    EXPECT_EQ(export_csv(path), expected) << "2 ranks x " << threads << " threads";
  }
}

// Rank 0 runs its episodes on the thread whose session it made before the run, as one process
// does: one session per worker (it used to run them on a thread of their own, which made a second
// session, about 150 ms, inside the first batch).
TEST_F(Mpi, RankZeroMakesOneSessionPerWorkerAsOneProcessDoes) {
  auto sessions = [](const std::string& err) {
    std::size_t n = 0;
    for (auto at = err.find("made for a worker thread"); at != std::string::npos;
         at = err.find("made for a worker thread", at + 1))
      ++n;
    return n;
  };
  const auto one = run(pretrain(db("s1.db"), "-n 100 -t 1", " --log-level trace"));
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(sessions(one.err), 1u) << one.err;
  const auto two =
      run(line(mpirun(2)) + " " + pretrain(db("s2.db"), "--mpi -n 100 -t 1", " --log-level trace"),
          120);
  ASSERT_EQ(two.status, 0) << two.err;
  EXPECT_EQ(sessions(two.err), 1u) << "rank 0 (the only rank that logs): " << two.err;
}

// Rank 1 sends its results and goes on with its next share: a send that waited until rank 0's
// hand-out thread took the message (up to its nap, about 200 us each, 1.1 ms per batch of 100)
// kept rank 1's worker idle. Here both ranks send 1 MiB before either receives; sends that wait
// for their receiver would wait forever.
TEST_F(Mpi, SendsReturnBeforeTheReceiverTakesThem) {
  auto argv = mpirun(2);
  argv.emplace_back(RANKS_EXCHANGE);
  const std::string out = (dir_ / "exchange.out").string(), err = (dir_ / "exchange.err").string();
  calfree::test::Child c(argv, dir_, out, err);
  const auto status = c.wait_for(30);
  if (!status) {  // the ranks spin in MPI_Send: end them, not only mpirun
    for (int r : {0, 1})
      if (const pid_t p = rank_pid(c.pid(), r)) ::kill(p, SIGKILL);
    c.kill(SIGKILL);
  }
  ASSERT_TRUE(status) << "both ranks still in send after 30 s: " << c.err();
  EXPECT_EQ(*status, 0) << c.err();
}

TEST_F(Mpi, WithoutMpiEveryProcessWouldRunTheWholeJobSoItIsRefused) {
  const auto path = db("plain.db");
  const auto r = run(line(mpirun(2)) + " " + pretrain(path, "-n 50"), 120);
  EXPECT_NE(r.status, 0);
  EXPECT_THAT(r.err, HasSubstr("started by an MPI launcher as one of 2 processes, without --mpi"));
  EXPECT_FALSE(std::filesystem::exists(path));
}

// Rank 1 alone gets a config naming a plugin that does not exist (mpirun's MPMD form): rank 0
// prints rank 1's message once, every rank exits 2, and no database is made.
TEST_F(Mpi, ARankThatFailsEndsTheRunWithItsMessageFromRankZero) {
  const auto path = db("bad.db");
  const auto r = run(line(mpirun(1)) + " " + pretrain(path, "--mpi -n 50") + " : -np 1 " +
                         pretrain(path, "--mpi -n 50 --set robot.plugin=no_such_robot"),
                     120);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("rank 1: "));
  EXPECT_THAT(r.err, HasSubstr("no_such_robot"));
  EXPECT_FALSE(std::filesystem::exists(path));
}

// SIGKILL of rank 1 in the middle of the run: mpirun ends the job, the file holds whole batches,
// and --resume on one process (another rank count) reaches the uninterrupted database.
TEST_F(Mpi, AKilledRankKeepsEveryCommittedBatchAndResumesWithAnyRankCount) {
  const auto full = db("full.db"), part = db("part.db");
  ASSERT_EQ(run(pretrain(full, "-n 600 -t 1")).status, 0);
  auto argv = mpirun(2);
  argv.push_back(kBin);
  for (const char* a : {"--log-level", "debug", "pretrain", "-c", cfg_.c_str(), "--no-report",
                        "--mpi", "-n", "600", "-t", "1", "--db", part.c_str()})
    argv.emplace_back(a);
  const std::string out = (dir_ / "kill.out").string(), err = (dir_ / "kill.err").string();
  calfree::test::Child c(argv, dir_, out, err);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (c.err().find("committed batch 2 ") == std::string::npos && c.running() &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(c.running()) << "the run ended before a rank could be killed:\n" << c.err();
  const pid_t victim = rank_pid(c.pid(), 1);
  ASSERT_GT(victim, 0) << "rank 1 not found among mpirun's children";
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  const auto status = c.wait_for(120);
  ASSERT_TRUE(status.has_value()) << "mpirun did not end after a rank was killed";
  EXPECT_NE(*status, 0);
  const long long done = episodes_done(part);
  EXPECT_GE(done, 25);
  EXPECT_LT(done, 600) << "the run was not cut short";
  EXPECT_EQ(done % 25, 0) << "not a whole number of batches";
  const auto resumed = run(pretrain(part, "--resume -t 2"));
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(export_csv(part), export_csv(full));
}

// SIGTERM to rank 0: it stops after the batch in hand and tells the others, every rank exits in
// order (130), and --resume on two ranks reaches the uninterrupted database.
TEST_F(Mpi, SigtermToRankZeroStopsEveryRankAndResumeOnTwoRanksFinishes) {
  const auto full = db("full_t.db"), part = db("part_t.db");
  ASSERT_EQ(run(pretrain(full, "-n 600 -t 1")).status, 0);
  auto argv = mpirun(2);
  argv.push_back(kBin);
  for (const char* a : {"--log-level", "debug", "pretrain", "-c", cfg_.c_str(), "--no-report",
                        "--json", "--mpi", "-n", "600", "-t", "1", "--db", part.c_str()})
    argv.emplace_back(a);
  const std::string out = (dir_ / "term.out").string(), err = (dir_ / "term.err").string();
  calfree::test::Child c(argv, dir_, out, err);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (c.err().find("committed batch 2 ") == std::string::npos && c.running() &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(c.running()) << "the run ended before it could be interrupted:\n" << c.err();
  const pid_t lead = rank_pid(c.pid(), 0);
  ASSERT_GT(lead, 0);
  ASSERT_EQ(::kill(lead, SIGTERM), 0);
  const auto status = c.wait_for(120);
  ASSERT_TRUE(status.has_value()) << "the ranks did not stop after SIGTERM";
  EXPECT_EQ(*status, 130) << c.err();
  const auto j = nlohmann::json::parse(c.out());
  EXPECT_TRUE(j["interrupted"].get<bool>());
  EXPECT_EQ(episodes_done(part), j["episodes_done"].get<long long>());
  const auto resumed = run(line(mpirun(2)) + " " + pretrain(part, "--mpi --resume -t 1"), 120);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(export_csv(part), export_csv(full));
}

}  // namespace
