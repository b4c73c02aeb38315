// pretrain / eval / track / db through the calfree program, with the real plugins (Bullet PA-10,
// projected and rendered cameras, the learners, SQLite).
#include <support/process.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

using calfree::test::run;
using calfree::test::write_file;
using ::testing::HasSubstr;

namespace {

const std::string kBin = CALFREE_BIN;
const std::filesystem::path kDir = std::filesystem::path(TEST_TMP);

std::string config(const std::string& name, const std::string& robot) {
  return write_file(kDir / name, "include: " + std::string(CALFREE_CONFIGS) +
                                     "/sim.yaml\n"
                                     "robot: {plugin: " +
                                     robot +
                                     "}\n"
                                     "vision: {plugin: projected}\n"
                                     "pretrain: {vision: '', batch: 25}\n");
}

std::string db(const std::string& name) {
  const auto p = (kDir / name).string();
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p + ext);
  return p;
}

std::string export_csv(const std::string& path) {
  const auto r = run(kBin + " db export " + path + " --csv");
  EXPECT_EQ(r.status, 0) << r.err;
  return r.out;
}

TEST(Pretrain, SameDatabaseForOneAndTwoThreads) {
  const auto cfg = config("mock.yaml", "mock");
  const auto one = db("one.db"), two = db("two.db");
  auto r = run(kBin + " pretrain -c " + cfg + " -n 400 --threads 1 --no-report --json --db " + one);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"episodes", "cells", "wall_s", "episodes_per_s", "hit", "neighbour", "cold", "failed"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["episodes"], 400);
  EXPECT_GT(j["cells"].get<int>(), 50);
  r = run(kBin + " pretrain -c " + cfg + " -n 400 --threads 2 --no-report --db " + two);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string a = export_csv(one), b = export_csv(two);
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, b);
}

TEST(Pretrain, PA10SameDatabaseForOneAndTwoThreads) {
  const auto cfg = config("pa10.yaml", "bullet_pa10");
  const auto one = db("pa10_one.db"), two = db("pa10_two.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 100 -t 1 --no-report --db " + one).status, 0);
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 100 -t 2 --no-report --db " + two).status, 0);
  EXPECT_EQ(export_csv(one), export_csv(two));
}

// Two workers rendering their own cameras (OSMesa) over their own Bullet worlds at once: the
// same database as one worker (and a parallel part of the ThreadSanitizer run).
TEST(Pretrain, RenderedCamerasSameDatabaseForOneAndTwoThreads) {
  const auto cfg = config("rendered.yaml", "bullet_pa10");
  const auto one = db("rendered_one.db"), two = db("rendered_two.db");
  for (const auto& [threads, path] : {std::pair{"1", one}, std::pair{"2", two}}) {
    const auto r = run(kBin + " pretrain -c " + cfg + " --set vision.plugin=rendered -n 16 -t " +
                       threads + " --no-report --db " + path);
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const std::string a = export_csv(one);
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 20);
  EXPECT_EQ(a, export_csv(two));
}

// Rendered pretraining on the PA-10's own scene (arm, table, floor) draws only the boxes where
// a marker-coloured shape may appear (render.markers_only, the default): the episodes, and so
// the database, are those of drawing the whole frames.
TEST(Pretrain, RenderedMarkersOnlyGivesTheDatabaseOfWholeFrames) {
  const auto cfg = config("rendered_boxes.yaml", "bullet_pa10");
  const auto boxes = db("rendered_boxes.db"), whole = db("rendered_whole.db");
  for (const auto& [flag, path] : {std::pair{"true", boxes}, std::pair{"false", whole}}) {
    const auto r = run(kBin + " pretrain -c " + cfg +
                       " --set vision.plugin=rendered --set vision.render.markers_only=" + flag +
                       " -n 12 -t 1 --no-report --db " + path);
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const std::string a = export_csv(boxes);
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 20);
  EXPECT_EQ(a, export_csv(whole));
}

TEST(Pretrain, InterruptedRunResumesToTheSameDatabase) {
  const auto cfg = config("pa10r.yaml", "bullet_pa10");
  const auto full = db("full.db"), part = db("part.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 600 --no-report --db " + full).status, 0);
  // SIGTERM right after the first of 24 batches is committed: the run stops after its current
  // batch, everything merged committed, and says it was interrupted (exit 130)
  const std::string out = (kDir / "part.out").string(), err = (kDir / "part.err").string();
  calfree::test::Child c({kBin, "--log-level", "debug", "pretrain", "-c", cfg, "-n", "600",
                          "--no-report", "--json", "--db", part},
                         kDir, out, err);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (c.err().find("committed batch ") == std::string::npos && c.running() &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(c.running()) << "the run ended before it could be interrupted:\n" << c.err();
  c.kill(SIGTERM);
  const auto status = c.wait_for(120);
  ASSERT_TRUE(status.has_value()) << "pretraining did not stop after SIGTERM";
  EXPECT_EQ(*status, 130) << c.err();
  const auto j = nlohmann::json::parse(c.out());
  EXPECT_TRUE(j["interrupted"].get<bool>());
  const auto s = run(kBin + " db stats " + part + " --json");
  ASSERT_EQ(s.status, 0) << s.err;
  const long long done =
      std::stoll(nlohmann::json::parse(s.out)["meta"]["episodes_done"].get<std::string>());
  EXPECT_GE(done, 25);
  EXPECT_LT(done, 600) << "not interrupted";
  EXPECT_EQ(done, j["episodes_done"].get<long long>());
  const auto resumed = run(kBin + " pretrain -c " + cfg + " --resume --no-report --db " + part);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_EQ(export_csv(full), export_csv(part));
}

TEST(Pretrain, ResumeRefusesAnotherSeed) {
  const auto cfg = config("seed.yaml", "mock");
  const auto p = db("seed.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 50 --seed 3 --no-report --db " + p).status, 0);
  const auto r = run(kBin + " pretrain -c " + cfg + " --resume --seed 4 --no-report --db " + p);
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--resume: the run used seed 3, not 4"));
}

TEST(Eval, ReportsRatesOnHeldOutTargets) {
  const auto cfg = config("eval.yaml", "mock");
  const auto p = db("eval.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 1500 --no-report --db " + p).status, 0);
  const auto r = run(kBin + " eval -c " + cfg + " --json -n 100 --db " + p);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"hit_rate", "neighbour_rate", "miss_rate", "mean_final_J",
                          "mean_tip_error_mm", "p95_tip_error_mm", "mean_moves"})
    EXPECT_TRUE(j.contains(key)) << key;
  const double sum = j["hit_rate"].get<double>() + j["neighbour_rate"].get<double>() +
                     j["miss_rate"].get<double>();
  EXPECT_NEAR(sum, 1.0, 1e-9);
  EXPECT_GT(j["hit_rate"].get<double>(), 0.5);
  EXPECT_EQ(j["regions"].size(), 8u);
  // it says which end condition it judged by, and where each value came from
  EXPECT_EQ(j["end_condition"]["stop_J"], 50.0);
  EXPECT_EQ(j["end_condition"]["stop_J_from"],
            "learner.stop_J (the default of learner plugin 'neighbour_spsa')");
  const auto k = run(kBin + " eval -c " + cfg + " --json -n 5 --set learner.stop_J=40 --db " + p);
  ASSERT_EQ(k.status, 0) << k.err;
  const auto e = nlohmann::json::parse(k.out)["end_condition"];
  EXPECT_EQ(e["stop_J"], 40.0);
  EXPECT_EQ(e["stop_J_from"], "learner.stop_J (--set learner.stop_J)");
  EXPECT_TRUE(e["stop_ball"].is_number());
  // the text's first line says the same
  const auto t = run(kBin + " eval -c " + cfg + " -n 5 --db " + p);
  ASSERT_EQ(t.status, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("else J < 50 px (stop_ball from learner.stop_ball (the default of "
                               "learner plugin 'neighbour_spsa'), stop_J from learner.stop_J (the "
                               "default of learner plugin 'neighbour_spsa'))\n"));
}

// eval rates a database by the configured learner's own DatabaseReacher (learner.hpp), never
// by a plugin it names: neighbour_spsa and database_only reach alike from the same keys, and a
// learner without the capability is refused in one line before anything moves.
TEST(Eval, RatesByTheLearnersDatabaseReacher) {
  const auto cfg = config("eval_reacher.yaml", "mock");
  const auto p = db("eval_reacher.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 400 --no-report --db " + p).status, 0);
  auto eval = [&](const std::string& learner) {
    return run(kBin + " eval -c " + cfg + " --json -n 40 --set learner.plugin=" + learner +
               " --db " + p);
  };
  const auto n = eval("neighbour_spsa"), d = eval("database_only");
  ASSERT_EQ(n.status, 0) << n.err;
  ASSERT_EQ(d.status, 0) << d.err;
  const auto jn = nlohmann::json::parse(n.out), jd = nlohmann::json::parse(d.out);
  for (const char* key : {"hit_rate", "neighbour_rate", "miss_rate", "first_move", "final"})
    EXPECT_EQ(jn[key], jd[key]) << key;
  EXPECT_GT(jn["hit_rate"].get<double>() + jn["neighbour_rate"].get<double>(), 0.5);
  const auto s = eval("spsa");
  EXPECT_EQ(s.status, 2);
  EXPECT_THAT(s.err, HasSubstr("eval needs a learner that reaches from the database alone "
                               "(calfree::DatabaseReacher, learner.hpp); learner plugin 'spsa' "
                               "has none"));
  EXPECT_EQ(s.out, "");
}

// calfree compare (issue 17): every method on the same held-out targets, the database unchanged;
// the JSON the issue names, the figure, and the peers' standing (the paper's gains reach
// nothing in px and mm; Broyden and the calibrated oracle reach; the database in one move).
// compare's "database" method is eval's run (database_only, eval.max_moves): on eval's held-out
// targets it scores exactly what eval scores. A sparse database, so that other targets would
// score otherwise; eval.seed equal to pretrain.seed, which must still not replay pretraining's
// own targets (it did in compare, which took eval.seed without eval's held-out stream).
TEST(Compare, DatabaseMethodScoresEvalsHeldOutTargets) {
  const auto cfg = config("compare_eval.yaml", "mock");
  const auto p = db("compare_eval.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 60 --seed 5 --no-report --db " + p).status, 0);
  const auto e = run(kBin + " eval -c " + cfg + " --json -n 40 --seed 5 --db " + p);
  ASSERT_EQ(e.status, 0) << e.err;
  const auto c = run(kBin + " compare -c " + cfg +
                     " --json -n 40 --seed 5 --methods database --db " + p + " --no-report");
  ASSERT_EQ(c.status, 0) << c.err;
  const double eval_success = nlohmann::json::parse(e.out)["final"]["success_rate"].get<double>();
  const double compare_success =
      nlohmann::json::parse(c.out)["methods"][0]["success_rate"].get<double>();
  EXPECT_GT(eval_success, 0.05);
  EXPECT_LT(eval_success, 0.95) << "the database is not sparse enough to tell targets apart";
  EXPECT_DOUBLE_EQ(compare_success, eval_success);
}

TEST(Compare, EveryMethodOnTheSameTargetsWithTheDatabaseUnchanged) {
  const auto cfg = config("compare.yaml", "mock");
  const auto p = db("compare.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 1500 --no-report --db " + p).status, 0);
  const std::string before = calfree::test::read_text(p);
  const auto out = (kDir / "compare_report").string();
  std::filesystem::remove_all(out);
  const auto r = run(kBin + " compare -c " + cfg + " --json -n 30 --db " + p + " --report " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::map<std::string, nlohmann::json> m;
  for (const auto& method : j["methods"]) m[method["name"].get<std::string>()] = method;
  for (const char* name : {"spsa_paper", "spsa", "neighbour_spsa", "database_mean", "database",
                           "broyden", "broyden_seeded", "calibrated"}) {
    ASSERT_TRUE(m.count(name)) << name;
    for (const char* key : {"success_rate", "median_moves", "p95_moves", "median_observations",
                            "mean_first_tip_error_mm", "mean_final_tip_error_mm", "wall_s"})
      EXPECT_TRUE(m[name].contains(key)) << name << " " << key;
    EXPECT_EQ(m[name]["targets"], 30);
  }
  EXPECT_LT(m["spsa_paper"]["success_rate"].get<double>(), 0.2);
  EXPECT_GE(m["broyden"]["success_rate"].get<double>(), 0.9);
  EXPECT_LE(m["broyden"]["median_moves"].get<double>(), 15);
  EXPECT_GE(m["calibrated"]["success_rate"].get<double>(), 0.95);
  EXPECT_LE(m["calibrated"]["median_moves"].get<double>(), 2);
  EXPECT_EQ(m["database"]["median_moves"].get<double>(), 1);
  EXPECT_EQ(m["database_mean"]["p95_moves"].get<double>(), 1);  // the paper's one move
  EXPECT_TRUE(std::filesystem::exists(out + "/compare.png"));
  EXPECT_TRUE(std::filesystem::exists(out + "/compare.csv"));
  EXPECT_EQ(calfree::test::read_text(p), before) << "compare changed the database";
  // a method it does not know: one line, exit 2
  const auto bad =
      run(kBin + " compare -c " + cfg + " -n 2 --no-report --methods spsa,nope --db " + p);
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("compare: unknown method 'nope'"));
}

// configs/paper.yaml as a reader starts from it (issue 14): its cold episodes converge with the
// paper's c = 30, alpha = 2.0 and J < 500, the online run fills the database, and a datum moves
// the arm to the target. scripts/paper.sh runs the whole experiment; this is a smaller version.
TEST(Paper, ThePapersSettingsConvergeAndTheirDataReach) {
  const std::string cfg = std::string(CALFREE_CONFIGS) + "/paper.yaml";
  const auto cold = db("paper_cold.db");
  auto r = run(kBin + " pretrain -c " + cfg + " --json --no-report -n 100 -t 2 --db " + cold +
               " --set pretrain.batch=100");
  ASSERT_EQ(r.status, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["cold"].get<int>(), 100);  // one batch into an empty database: all cold
  EXPECT_GE(j["converged_rate"]["cold"].get<double>(), 0.9);
  EXPECT_EQ(j["converged"].get<int>(),
            static_cast<int>(std::lround(100 * j["converged_rate"]["cold"].get<double>())));

  const auto online = db("paper_online.db");
  r = run(kBin + " pretrain -c " + cfg + " --json --no-report -n 300 --db " + online);
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["threads"].get<int>(), 1);  // the config's online run: one worker, batch 1
  EXPECT_GT(j["hit"].get<int>(), 100);    // later episodes find the data of earlier ones
  EXPECT_GE(j["converged"].get<int>(), 285);

  r = run(kBin + " eval -c " + cfg + " --json -n 100 --db " + online);
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_GT(j["hit_rate"].get<double>(), 0.6);
  EXPECT_GE(j["first_move"]["hit_success_rate"].get<double>(), 0.7);
}

TEST(Track, FollowsTheBallOnTheRenderedCameras) {
  const auto cfg = config("track.yaml", "bullet_pa10");
  const auto p = db("track.db");
  ASSERT_EQ(run(kBin + " pretrain -c " + cfg + " -n 1500 --no-report --db " + p).status, 0);
  const auto out = (kDir / "track_report").string();
  const auto frames = (kDir / "track_frames").string();
  std::filesystem::remove_all(frames);
  const auto r = run(kBin + " track -c " + cfg + " --set vision.plugin=rendered -d 4 --json --db " +
                     p + " --report " + out + " --save-frames " + frames);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["loop_hz"].get<double>(), 100, 1);
  EXPECT_GT(j["db_hit_rate"].get<double>(), 0.5);
  // it follows the ball (which starts 300 mm away): about 8 mm after the warm-up here, against
  // some 60 mm for an arm that lags the ball by a third of a second
  EXPECT_LT(j["mean_error_mm"].get<double>(), 35);
  RecordProperty("mean_error_mm", std::to_string(j["mean_error_mm"].get<double>()));
  EXPECT_TRUE(std::filesystem::exists(out + "/tracking.png"));
  EXPECT_TRUE(std::filesystem::exists(out + "/track.csv"));
  // what the cameras saw, one PNG per camera and cycle
  EXPECT_TRUE(std::filesystem::exists(frames + "/a_000000.png"));
  EXPECT_TRUE(std::filesystem::exists(frames + "/b_000399.png"));
}

// tests/rigs: the rigs scripts/rigs.sh runs (issue 15's set, none of them the default). Each is a
// valid config whose cameras see the tip at home (the hand-eye condition `check --session` checks).
TEST(Rigs, EveryTestRigIsAValidConfigWhoseCamerasSeeTheTip) {
  int rigs = 0;
  for (const auto& f : std::filesystem::directory_iterator(std::string(CALFREE_TESTS) + "/rigs")) {
    if (f.path().extension() != ".yaml") continue;
    ++rigs;
    const auto r = run(kBin + " check --session --json -c " + f.path().string());
    EXPECT_EQ(r.status, 0) << f.path() << ": " << r.err;
    if (r.status == 0) {
      EXPECT_TRUE(nlohmann::json::parse(r.out)["valid"].get<bool>());
    }
  }
  EXPECT_GE(rigs, 8);
}

// A rig the defaults were not tuned for (tests/rigs/rolled.yaml: both images rolled 30 degrees),
// with a database of 5000 episodes pretrained from nothing into `name`, and what
// `calfree track -d 10 --json` says on it with `sets` (--set KEY=VALUE ...).
struct RolledRig {
  const std::string rig = std::string(CALFREE_TESTS) + "/rigs/rolled.yaml";
  std::string path;
  explicit RolledRig(const std::string& name) : path(db(name)) {
    EXPECT_EQ(run(kBin + " pretrain -c " + rig + " -n 5000 --no-report --db " + path).status, 0);
  }
  nlohmann::json track(const std::string& sets) const {
    const auto r =
        run(kBin + " track -c " + rig + " " + sets + " -d 10 --json --no-report --db " + path);
    EXPECT_EQ(r.status, 0) << r.err;
    return nlohmann::json::parse(r.out);
  }
};

// The rolled rig and a ball at 200 mm/s, twice the paper's: it slips out of a view again and again.
// on_lost: hold keeps the arm where it lost the ball and waits for it to come round; on_lost:
// recover (the default) backs off toward home and has it back sooner, every time.
TEST(Track, RecoversAFastBallOnARolledRig) {
  const RolledRig rolled("track_rolled.db");
  ASSERT_FALSE(::testing::Test::HasFailure());  // the pretraining
  auto tracked = [&](const std::string& on_lost) {
    return rolled.track("--set track.on_lost=" + on_lost + " --set track.speed_mm_s=200");
  };
  const auto hold = tracked("hold"), recover = tracked("recover");
  for (const auto* j : {&hold, &recover})
    RecordProperty((j == &hold ? "hold" : "recover"),
                   j->at("mean_error_mm").dump() + " mm, lost " + j->at("lost_fraction").dump());
  const double hold_lost = hold["lost_fraction"].get<double>();
  EXPECT_GT(hold_lost, 0.2);                                           // 0.46 here
  EXPECT_LT(recover["lost_fraction"].get<double>(), 0.5 * hold_lost);  // 0.14
  EXPECT_LT(recover["mean_error_mm"].get<double>(),
            hold["mean_error_mm"].get<double>() - 10);  // 31 mm against 70
  EXPECT_GT(recover["losses"].get<int>(), 0);
  // every loss but perhaps one at the very end came back
  EXPECT_GE(recover["recoveries"].get<int>(), recover["losses"].get<int>() - 1);
  EXPECT_TRUE(recover.contains("lost_why"));
}

// track.remember_tip (engine/tip_memory.hpp), the rolled rig and the 100 mm/s ball: the tip that
// reaches the ball slips behind it from a camera most of the time. Taken for a lost view, that
// backs the arm off the ball a quarter of the time; with the marker where the camera last saw it
// the loop never loses the ball and stays closer to it.
TEST(Track, TakesATipHiddenBehindTheBallToBeWhereItWasLastSeen) {
  const RolledRig rolled("track_remember.db");
  ASSERT_FALSE(::testing::Test::HasFailure());  // the pretraining
  const auto off = rolled.track("--set track.remember_tip=false"),
             on = rolled.track("--set track.remember_tip=true");
  RecordProperty("off", off["mean_error_mm"].dump() + " mm, lost " + off["lost_fraction"].dump());
  RecordProperty("on", on["mean_error_mm"].dump() + " mm, lost " + on["lost_fraction"].dump() +
                           ", remembered " + on["tip_remembered_fraction"].dump());
  EXPECT_EQ(off["tip_remembered_fraction"].get<double>(), 0);
  EXPECT_GT(off["lost_fraction"].get<double>(), 0.1);  // 0.24 here
  EXPECT_GT(off["lost_why"].value("tip marker in camera A hidden behind the target", 0) +
                off["lost_why"].value("tip marker in camera B hidden behind the target", 0),
            0)
      << off["lost_why"].dump();
  EXPECT_GT(on["tip_remembered_fraction"].get<double>(), 0.2);                              // 0.69
  EXPECT_LT(on["lost_fraction"].get<double>(), 0.25 * off["lost_fraction"].get<double>());  // 0
  EXPECT_LT(on["mean_error_mm"].get<double>(),
            off["mean_error_mm"].get<double>() - 2);  // 7.7 mm against 12.6
  // what is still lost is not a hidden marker: a filled-in one is no reason
  for (const auto& [why, cycles] : on["lost_why"].items())
    EXPECT_EQ(why.find("tip marker"), std::string::npos) << why << ": " << cycles;
}

// on_miss: learner: with nothing in the database the loop still closes in on a ball at rest by
// SPSA iterations streamed to the arm; on_miss: hold never moves it.
TEST(Track, LearnerOnMissApproachesTheBallWithAnEmptyDatabase) {
  const auto cfg = config("track_spsa.yaml", "bullet_pa10");
  auto final_error = [&](const std::string& on_miss) {
    const auto p = db("track_spsa_" + on_miss + ".db");
    const auto out = (kDir / ("track_spsa_" + on_miss)).string();
    const auto r = run(kBin + " track -c " + cfg + " --set track.on_miss=" + on_miss +
                       " --set track.speed_mm_s=0 --set track.warmup_s=0 -d 8 --json --db " + p +
                       " --report " + out);
    EXPECT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["db_hit_rate"].get<double>(), 0.0);
    // the last row of the trace: error_mm is the eighth column
    std::ifstream csv(out + "/track.csv");
    std::string line, last;
    while (std::getline(csv, line)) last = line;
    std::stringstream row(last);
    std::string cell;
    for (int i = 0; i < 8; ++i) std::getline(row, cell, ',');
    return std::stod(cell);
  };
  const double held = final_error("hold");
  const double spsa = final_error("learner");
  // tracking only reads: the missing database file was not made
  EXPECT_FALSE(std::filesystem::exists(kDir / "track_spsa_hold.db"));
  EXPECT_NEAR(held, 305.9, 1.0);  // never moved from home
  EXPECT_LT(spsa, held - 50);
}

TEST(Track, LearnerOnMissNeedsALearnerWithAStreamingOptimiser) {
  const auto cfg = config("track_spsa_dbonly.yaml", "mock");
  const auto r = run(kBin + " track -c " + cfg +
                     " --set learner.plugin=database_only --set track.on_miss=learner -d 1 --db " +
                     db("track_spsa_dbonly.db"));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err,
              HasSubstr("on_miss: learner needs a learner with a streaming optimiser (learner "
                        "plugin 'database_only' has none"));
}

TEST(Database, ForeignFileIsRefusedAndKept) {
  const auto cfg = config("bad.yaml", "mock");
  const auto p = write_file(kDir / "notes.db", "not a database\n");
  const auto r = run(kBin + " pretrain -c " + cfg + " -n 5 --no-report --db " + p);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("notes.db"));
  std::ifstream in(p);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text, "not a database\n");
}

}  // namespace
