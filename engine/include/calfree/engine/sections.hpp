// The engine's own config sections: one typed struct each, whose member initializers are the
// defaults and whose fields() name each key once with its unit, range and doc (the typed
// parameters of calfree/params.hpp). engine_sections() is their schemas (validation, `calfree
// check`, docs/config.md); Setup::section<S>() loads one from the validated config. Plugins
// declare their sections in the plugin.
#pragma once

#include <calfree/camera.hpp>
#include <calfree/database.hpp>
#include <calfree/engine/recovery.hpp>
#include <calfree/engine/trajectory.hpp>
#include <calfree/environment.hpp>
#include <calfree/params.hpp>
#include <calfree/plugin.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <tuple>

namespace calfree::engine {

// One camera of the rig (cameras.a.*, cameras.b.*); `name` ("camera A") is in the docs.
struct CameraParameters {
  Vec3 position_mm = Vec3::Zero();
  Vec3 look_at_mm{300, 0, 0};
  Vec3 up{0, 0, 1};
  double fov_deg = 60;
  static Fields<CameraParameters> fields(const std::string& name) {
    using P = CameraParameters;
    using namespace param;
    return {
        field("position_mm", &P::position_mm, "mm",
              name + " position in the robot's camera mount frame (origin at the tip marker)"),
        field("look_at_mm", &P::look_at_mm, "mm",
              "point in the mount frame that " + name + " looks at (its optical axis)"),
        field("up", &P::up, "",
              "direction in the mount frame that appears upwards in " + name + "'s image"),
        field("fov_deg", &P::fov_deg, "deg", "vertical field of view of " + name, 1, 170),
    };
  }
};

// `cameras`: the two hand-eye cameras and the grid; the database depends on all of it
// (Setup::fingerprint). make_rig() makes the CameraRig.
struct CamerasSection {
  static constexpr const char* kSection = "cameras";
  int width = 320;
  int height = 240;
  GridSize grid;  // 13 x 20, the paper's
  CameraParameters a{.position_mm = Vec3(-150, 100, 80)};
  CameraParameters b{.position_mm = Vec3(-150, -100, 80)};
  static Fields<CamerasSection> fields() {
    using P = CamerasSection;
    using namespace param;
    return list<P>(field("width", &P::width, "px", "image width of both cameras", 16, 8192),
                   field("height", &P::height, "px", "image height of both cameras", 16, 8192),
                   group("grid.", &P::grid,
                         Fields<GridSize>{
                             field("rows", &GridSize::rows, "cells",
                                   "grid rows the image is divided into (paper: 13)", 1, 1000),
                             field("cols", &GridSize::cols, "cells",
                                   "grid columns the image is divided into (paper: 20)", 1, 1000),
                         }),
                   group("a.", &P::a, CameraParameters::fields("camera A")),
                   group("b.", &P::b, CameraParameters::fields("camera B")));
  }
};

// `database`: the database file and how its cells answer.
struct DatabaseSection {
  static constexpr const char* kSection = "database";
  std::string path = "out/calfree.db";
  AnswerOptions answer;  // affine, its defaults
  static Fields<DatabaseSection> fields() {
    using P = DatabaseSection;
    using A = AnswerOptions;
    using namespace param;
    return list<P>(
        field("path", &P::path, "", "database file (SQLite), relative to the working directory"),
        group("", &P::answer,
              Fields<A>{
                  one_of("answer", &A::mode, {{"affine", A::Mode::Affine}, {"mean", A::Mode::Mean}},
                         "how a cell answers a view: affine (a local model of the move in the "
                         "target's image offsets, fitted by regularised least squares to the "
                         "cell's samples and, where it has too few, its neighbours') or mean (the "
                         "paper: the cell's mean move)"),
                  field("fit_min_samples", &A::min_fit_samples, "",
                        "answer affine: samples a fit needs; a cell with fewer pools the cells "
                        "within 1, then 2 cells of it (never beyond the search window), else "
                        "answers with its mean",
                        5, 1e9),
                  field("fit_ridge_px2", &A::ridge_px2, "px^2",
                        "answer affine: ridge regularisation of the fit, added to the offsets' "
                        "per-sample covariance (larger: flatter models)",
                        0, 1e6),
                  field("fit_max_condition", &A::max_condition, "",
                        "answer affine: a fit whose regularised covariance has a larger "
                        "condition number answers with the cell mean",
                        1, 1e15),
              }));
  }
};

// `targets`: the box pretraining, eval and reach draw targets from (its corners in order:
// check_engine_section).
struct TargetsSection {
  static constexpr const char* kSection = "targets";
  Vec3 min_mm{600, -200, 450};
  Vec3 max_mm{900, 200, 750};
  static Fields<TargetsSection> fields() {
    using P = TargetsSection;
    using namespace param;
    return {
        field("min_mm", &P::min_mm, "mm",
              "lower corner of the box targets are drawn from, robot base frame"),
        field("max_mm", &P::max_mm, "mm",
              "upper corner of the box targets are drawn from, robot base frame"),
    };
  }
};

// `pretrain`: a pretraining run (`calfree pretrain`; its flags override these).
struct PretrainSection {
  static constexpr const char* kSection = "pretrain";
  std::int64_t episodes = 2000;
  std::int64_t batch = 64;
  int threads = 0;
  std::uint64_t seed = 1;
  std::string vision;
  static Fields<PretrainSection> fields() {
    using P = PretrainSection;
    using namespace param;
    return {
        field("episodes", &P::episodes, "", "episodes of a pretraining run", 1, 1e9),
        field("batch", &P::batch, "",
              "episodes per batch: they read the database as it was at the batch's start; one "
              "transaction per batch",
              1, 1e6),
        field("threads", &P::threads, "", "worker threads; 0 = every core", 0, 1024),
        field("seed", &P::seed, "", "run seed: episode i is seeded from (seed, i)", 0, 9e15),
        field("vision", &P::vision, "",
              "vision plugin of the pretraining episodes; empty: the vision section's. "
              "`projected` is the exact, fast projection of the same scene through the same "
              "cameras, which `rendered` matches within 1 px"),
    };
  }
};

// `eval`: the held-out targets of `calfree eval` and `calfree compare`.
struct EvalSection {
  static constexpr const char* kSection = "eval";
  std::int64_t targets = 200;
  std::uint64_t seed = 7;
  std::int64_t max_moves = 4;
  static Fields<EvalSection> fields() {
    using P = EvalSection;
    using namespace param;
    return {
        field("targets", &P::targets, "", "held-out targets", 1, 1e9),
        field("seed", &P::seed, "",
              "seed of the held-out targets (a stream distinct from pretraining's)", 0, 9e15),
        field("max_moves", &P::max_moves, "",
              "database moves per target for the final figures: the first and up to max_moves "
              "- 1 corrections (learner.db_corrections for evaluation)",
              1, 1000),
    };
  }
};

// `track`: the tracking loop of `calfree track` (the ball's path: TrajectoryParameters; while
// the ball is lost: Recovery).
struct TrackSection {
  static constexpr const char* kSection = "track";
  double duration_s = 20;
  double rate_hz = 100;
  double warmup_s = 3.0;
  TrajectoryParameters path;
  double smoothing_s = 0.1;
  double aim = 0.6;
  bool remember_tip = true;
  std::string on_miss = "neighbour";
  int search_window = 2;
  double settle_s = 0.3;
  std::string on_lost = "recover";
  Recovery::Options recover;
  static Fields<TrackSection> fields() {
    using P = TrackSection;
    using R = Recovery::Options;
    using namespace param;
    return list<P>(
        field("duration_s", &P::duration_s, "s", "robot time the task runs", 0.01, 1e6),
        field("rate_hz", &P::rate_hz, "Hz", "control rate, in robot time", 1, 10000),
        field("warmup_s", &P::warmup_s, "s",
              "robot time at the start left out of the error figures: the first approach from "
              "home (about 1.5 s for the default ball, 300 mm away)",
              0, 1e6),
        group("", &P::path, TrajectoryParameters::fields()),
        field("smoothing_s", &P::smoothing_s, "s",
              "time constant of the filter (alpha-beta) on the ball's position that the "
              "database readings give (tip + the cell's move); 0: no filter",
              0, 10),
        field("aim", &P::aim, "ball radii",
              "how far past the ball the loop aims: the database's moves end where J met the "
              "end condition, short of the ball along the way they came in each image; the "
              "loop answers each view as if the ball were this many of its image radii "
              "farther along the line from the tip to it (in proportion when it is nearer than "
              "a radius; nothing where the vision reports no radius). 0: the database's goal; "
              "0.6: 6 to 15 mm on the rigs of tests/rigs, 0.3 up to 16 mm, 0.8 up to 16 mm "
              "(engine/aim.hpp, docs/answers.md)",
              0, 5),
        field("remember_tip", &P::remember_tip, "",
              "a tip marker a camera misses, for any reason (mostly: hidden behind the ball the "
              "tip has reached), is where that camera last saw it: the cameras are fixed on the "
              "tool, so it does not move in their images (engine/tip_memory.hpp). Set false for "
              "cameras on a link that a joint moves against the tip's; false: such a cycle is "
              "a lost view (on_lost)"),
        one_of("on_miss", &P::on_miss, {"hold", "neighbour", "learner"},
               "what the loop does when the database has no datum for the key: hold the last "
               "goal, use the nearest datum in the search area, or take one iteration of the "
               "learner's streaming optimiser (its StreamingOptimiser, learner.hpp: spsa and "
               "neighbour_spsa take one SPSA iteration with their gains, learner.spsa.*)"),
        field("search_window", &P::search_window, "cells", "search area for on_miss: neighbour", 0,
              20),
        field("settle_s", &P::settle_s, "s",
              "on_miss: learner: longest wait for the arm to reach a goal the learner's "
              "optimiser streamed (an SPSA perturbation) before J is taken there",
              0.001, 100),
        one_of("on_lost", &P::on_lost, {"recover", "hold", "home"},
               "what the loop does while a camera has lost the ball: recover (from the ball "
               "filter's last estimate, the last database answer, back off toward the home "
               "pose, where the whole target box is in view, until both cameras see the ball "
               "again; engine/recovery.hpp), hold the last goal, or head straight home"),
        group("recover.", &P::recover,
              Fields<R>{
                  field("predict_s", &R::predict_s, "s",
                        "on_lost: recover: how long the loop first follows the filter's "
                        "prediction of the ball past its last reading (0: it backs off at once; "
                        "on the rigs of tests/rigs, 0.3 s lost the ball for longer: "
                        "scripts/rigs.sh)",
                        0, 100),
                  field("backoff_mm_s", &R::backoff_mm_s, "mm/s",
                        "on_lost: recover: how fast the goal backs off from the ball's last "
                        "estimate toward home (a ball hidden behind the tip or past the image's "
                        "edge comes back into view as the distance grows); at home it stays. On "
                        "tests/rigs, 75 mm/s and 150 mm/s kept the ball out of view longer; 300 "
                        "to 1000 mm/s did about as well as each other (scripts/rigs.sh)",
                        1, 1e4),
              }));
  }
};

// `report`: where the jobs write what they report (--report overrides it).
struct ReportSection {
  static constexpr const char* kSection = "report";
  std::string dir = "out";
  static Fields<ReportSection> fields() {
    using P = ReportSection;
    using namespace param;
    return {
        field("dir", &P::dir, "",
              "folder for figures (PNG), traces (CSV) and summaries (JSON), relative to the "
              "working directory"),
    };
  }
};

// `truth`: where the error figures come from off simulation (engine/truth.hpp).
struct TruthSection {
  static constexpr const char* kSection = "truth";
  std::string url;
  double timeout_s = 1.0;
  static Fields<TruthSection> fields() {
    using P = TruthSection;
    using namespace param;
    return {
        field("url", &P::url, "",
              "where the error figures of reach, eval and track come from off simulation (a "
              "simulated robot's scene is its own truth): the /truth URL of `calfree twin` "
              "(http://127.0.0.1:8090/truth, loopback), or any HTTP server answering its JSON "
              "(docs/serial-protocol.md); empty: none, and those figures are null on hardware. "
              "--truth URL sets it"),
        field("timeout_s", &P::timeout_s, "s", "longest wait for one answer from truth.url", 0.01,
              60),
    };
  }
};

// `episode`: the limits of one episode (the SDK's EpisodeLimits, its defaults).
struct EpisodeSection {
  static constexpr const char* kSection = "episode";
  EpisodeLimits limits;
  static Fields<EpisodeSection> fields() {
    using P = EpisodeSection;
    using L = EpisodeLimits;
    using namespace param;
    return group("", &P::limits,
                 Fields<L>{
                     field("max_moves", &L::max_moves, "", "moves one episode may make", 1, 1e6),
                     field("max_observations", &L::max_observations, "",
                           "observations one episode may make", 1, 1e6),
                 });
  }
};

// Every engine section above, once: engine_sections() lists their schemas from it, and Setup
// holds one of each, loaded when the config is (Setup::section<S>()).
using EngineSections =
    std::tuple<CamerasSection, DatabaseSection, TargetsSection, PretrainSection, EvalSection,
               TrackSection, ReportSection, TruthSection, EpisodeSection>;

// Section name -> schema, for every engine section of EngineSections.
const std::map<std::string, Schema>& engine_sections();
// The plugin sections: robot, vision, learner, with the kind each holds.
const std::map<std::string, PluginKind>& plugin_sections();

// The checks across keys of an engine section that its schema cannot state (the targets box's
// corners in order, the track's waypoints), making nothing; ConfigError at the key. Setup runs
// them on every section, so `calfree check` refuses what a job would.
void check_engine_section(const std::string& name, const Params& params);
// Builds the camera rig from the validated `cameras` section; ConfigError at the key for a
// camera whose pose cannot be made (looking at itself, up along its axis).
CameraRig make_rig(const Params& cameras);

}  // namespace calfree::engine
