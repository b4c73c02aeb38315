#include <calfree/engine/sections.hpp>
#include <calfree/engine/trajectory.hpp>

#include <cmath>

namespace calfree::engine {
namespace {

Schema camera_keys(const std::string& cam, const Vec3& position) {
  const std::string name = cam == "a" ? "camera A" : "camera B";
  return {
      param::vec3(cam + ".position_mm", position, "mm",
                  name + " position in the robot's camera mount frame (origin at the tip marker)"),
      param::vec3(cam + ".look_at_mm", {300, 0, 0}, "mm",
                  "point in the mount frame that " + name + " looks at (its optical axis)"),
      param::vec3(cam + ".up", {0, 0, 1}, "",
                  "direction in the mount frame that appears upwards in " + name + "'s image"),
      param::number(cam + ".fov_deg", 60, "deg", "vertical field of view of " + name, 1, 170),
  };
}

Schema cameras_schema() {
  Schema s = {
      param::integer("width", 320, "px", "image width of both cameras", 16, 8192),
      param::integer("height", 240, "px", "image height of both cameras", 16, 8192),
      param::integer("grid.rows", 13, "cells", "grid rows the image is divided into (paper: 13)", 1,
                     1000),
      param::integer("grid.cols", 20, "cells", "grid columns the image is divided into (paper: 20)",
                     1, 1000),
  };
  for (auto& k : camera_keys("a", {-150, 100, 80})) s.push_back(k);
  for (auto& k : camera_keys("b", {-150, -100, 80})) s.push_back(k);
  return s;
}

}  // namespace

const std::map<std::string, Schema>& engine_sections() {
  static const std::map<std::string, Schema> sections = {
      {"cameras", cameras_schema()},
      {"database",
       {param::text("path", "out/calfree.db",
                    "database file (SQLite), relative to the working directory"),
        param::text("answer", "affine",
                    "how a cell answers a view: affine (a local model of the move in the "
                    "target's image offsets, fitted by regularised least squares to the cell's "
                    "samples and, where it has too few, its neighbours') or mean (the paper: the "
                    "cell's mean move)",
                    {"affine", "mean"}),
        param::integer("fit_min_samples", 12, "",
                       "answer affine: samples a fit needs; a cell with fewer pools the cells "
                       "within 1, then 2 cells of it (never beyond the search window), else "
                       "answers with its mean",
                       5, 1e9),
        param::number("fit_ridge_px2", 1.0, "px^2",
                      "answer affine: ridge regularisation of the fit, added to the offsets' "
                      "per-sample covariance (larger: flatter models)",
                      0, 1e6),
        param::number("fit_max_condition", 1e6, "",
                      "answer affine: a fit whose regularised covariance has a larger condition "
                      "number answers with the cell mean",
                      1, 1e15)}},
      {"targets",
       {param::vec3("min_mm", {600, -200, 450}, "mm",
                    "lower corner of the box targets are drawn from, robot base frame"),
        param::vec3("max_mm", {900, 200, 750}, "mm",
                    "upper corner of the box targets are drawn from, robot base frame")}},
      {"pretrain",
       {param::integer("episodes", 2000, "", "episodes of a pretraining run", 1, 1e9),
        param::integer("batch", 64, "",
                       "episodes per batch: they read the database as it was at the batch's "
                       "start; one transaction per batch",
                       1, 1e6),
        param::integer("threads", 0, "", "worker threads; 0 = every core", 0, 1024),
        param::integer("seed", 1, "", "run seed: episode i is seeded from (seed, i)", 0, 9e15),
        param::text("vision", "",
                    "vision plugin of the pretraining episodes; empty: the vision section's. "
                    "`projected` is the exact, fast projection of the same scene through the same "
                    "cameras, which `rendered` matches within 1 px")}},
      {"eval",
       {param::integer("targets", 200, "", "held-out targets", 1, 1e9),
        param::integer("seed", 7, "",
                       "seed of the held-out targets (a stream distinct from pretraining's)", 0,
                       9e15),
        param::integer("max_moves", 4, "",
                       "database moves per target for the final figures: the first and up to "
                       "max_moves - 1 corrections (learner.db_corrections for evaluation)",
                       1, 1000)}},
      {"track",
       {param::number("duration_s", 20, "s", "robot time the task runs", 0.01, 1e6),
        param::number("rate_hz", 100, "Hz", "control rate, in robot time", 1, 10000),
        param::number("warmup_s", 3.0, "s",
                      "robot time at the start left out of the error figures: the first "
                      "approach from home (about 1.5 s for the default ball, 300 mm away)",
                      0, 1e6),
        param::text("trajectory", "circle", "path of the ball",
                    {"circle", "line", "random_walk", "waypoints"}),
        param::number("speed_mm_s", 100, "mm/s", "speed of the ball along its path", 0, 1e4),
        param::vec3("center_mm", {750, 0, 600}, "mm", "circle centre / random-walk start"),
        param::number("radius_mm", 100, "mm", "circle radius (in the y-z plane)", 1, 1e4),
        param::vec3("from_mm", {750, -150, 600}, "mm", "line: one end"),
        param::vec3("to_mm", {750, 150, 600}, "mm", "line: the other end"),
        param::numbers("waypoints_mm", {700, -100, 550, 800, 100, 650, 700, 100, 550}, "mm",
                       "waypoints: x, y, z of each point in turn, visited in a loop"),
        param::integer("seed", 3, "", "seed of the random walk", 0, 9e15),
        param::number("smoothing_s", 0.1, "s",
                      "time constant of the filter (alpha-beta) on the ball's position that "
                      "the database readings give (tip + the cell's move); 0: no filter",
                      0, 10),
        param::number("aim", 0.35, "",
                      "how far past the database's goal the loop aims: its moves end where J met "
                      "the end condition, a ball's radius or so from the target in the images; "
                      "the loop answers each view as if the ball were this share of those "
                      "residual offsets (Database::goal_offsets) farther, so the tip closes in "
                      "(0: the database's goal; 1: the marker over the ball's centre in both "
                      "images, inside the ball, where it is hidden; 0.35 closes in to under 20 mm "
                      "on most rigs of tests/rigs, and on_lost: recover backs off when the tip "
                      "hides the ball: docs/answers.md)",
                      0, 2),
        param::text("on_miss", "neighbour",
                    "what the loop does when the database has no datum for the key: hold the "
                    "last goal, use the nearest datum in the search area, or take one SPSA "
                    "iteration with the learner's gains (learner.spsa.*; needs the spsa or "
                    "neighbour_spsa learner)",
                    {"hold", "neighbour", "spsa"}),
        param::integer("search_window", 2, "cells", "search area for on_miss: neighbour", 0, 20),
        param::number("spsa_settle_s", 0.3, "s",
                      "on_miss: spsa: longest wait for the arm to reach a perturbation before "
                      "J is taken there",
                      0.001, 100),
        param::text("on_lost", "recover",
                    "what the loop does while a camera has lost the ball: recover (from the "
                    "ball filter's last estimate, the last database answer, back off toward the "
                    "home pose, where the whole target box is in view, until both cameras see "
                    "the ball again; engine/recovery.hpp), hold the last goal, or head straight "
                    "home",
                    {"recover", "hold", "home"}),
        param::number("recover.predict_s", 0, "s",
                      "on_lost: recover: how long the loop first follows the filter's prediction "
                      "of the ball past its last reading (0: it backs off at once; on the rigs "
                      "of tests/rigs, 0.3 s lost the ball for longer: scripts/rigs.sh)",
                      0, 100),
        param::number("recover.backoff_mm_s", 300, "mm/s",
                      "on_lost: recover: how fast the goal backs off from the ball's last "
                      "estimate toward home (a ball hidden behind the tip or past the image's "
                      "edge comes back into view as the distance grows); at home it stays. On "
                      "tests/rigs, 75 mm/s and 150 mm/s kept the ball out of view longer; 300 "
                      "to 1000 mm/s did about as well as each other (scripts/rigs.sh)",
                      1, 1e4)}},
      {"report",
       {param::text("dir", "out",
                    "folder for figures (PNG), traces (CSV) and summaries (JSON), "
                    "relative to the working directory")}},
      {"truth",
       {param::text("url", "",
                    "where the error figures of reach, eval and track come from off simulation "
                    "(a simulated robot's scene is its own truth): the /truth URL of `calfree "
                    "twin` (http://127.0.0.1:8090/truth, loopback), or any HTTP server answering "
                    "its JSON (docs/serial-protocol.md); empty: none, and those figures are null "
                    "on hardware. --truth URL sets it"),
        param::number("timeout_s", 1.0, "s", "longest wait for one answer from truth.url", 0.01,
                      60)}},
      {"episode",
       {param::integer("max_moves", 300, "", "moves one episode may make", 1, 1e6),
        param::integer("max_observations", 600, "", "observations one episode may make", 1, 1e6)}},
  };
  return sections;
}

const std::map<std::string, PluginKind>& plugin_sections() {
  static const std::map<std::string, PluginKind> sections = {{"robot", PluginKind::Robot},
                                                             {"vision", PluginKind::Vision},
                                                             {"learner", PluginKind::Learner}};
  return sections;
}

namespace {
Pose camera_pose(const Params& p, const std::string& cam) {
  const Vec3 position = p.vec3(cam + ".position_mm");
  const Vec3 target = p.vec3(cam + ".look_at_mm");
  const Vec3 up = p.vec3(cam + ".up");
  const Vec3 z = target - position;
  if (z.norm() < 1e-6) p.fail(cam + ".look_at_mm", "must differ from position_mm");
  const Vec3 zn = z.normalized();
  const Vec3 x = zn.cross(up);
  if (up.norm() < 1e-9 || x.norm() < 1e-6 * up.norm())
    p.fail(cam + ".up", "must not be parallel to the viewing direction");
  // camera frame: x right, y down, z forward
  Eigen::Matrix3d r;
  r.col(0) = x.normalized();
  r.col(2) = zn;
  r.col(1) = zn.cross(r.col(0));
  Pose pose = Pose::Identity();
  pose.linear() = r;
  pose.translation() = position;
  return pose;
}
}  // namespace

void check_engine_section(const std::string& name, const Params& params) {
  if (name == "targets") {
    const Vec3 lo = params.vec3("min_mm"), hi = params.vec3("max_mm");
    if ((lo.array() > hi.array()).any())
      params.fail("max_mm", "must not be below min_mm on any axis");
  } else if (name == "track") {
    Trajectory{params};  // its constructor checks the path's keys
  }
}

CameraRig make_rig(const Params& p) {
  CameraRig rig;
  rig.grid.rows = static_cast<int>(p.integer("grid.rows"));
  rig.grid.cols = static_cast<int>(p.integer("grid.cols"));
  const char* names[2] = {"a", "b"};
  for (int i = 0; i < 2; ++i) {
    CameraModel& c = rig.cameras[i];
    c.width = static_cast<int>(p.integer("width"));
    c.height = static_cast<int>(p.integer("height"));
    c.fov_y_deg = p.number(std::string(names[i]) + ".fov_deg");
    c.mount = camera_pose(p, names[i]);
  }
  return rig;
}

AnswerOptions make_answer_options(const Params& p) {
  AnswerOptions o;
  o.mode = p.text("answer") == "mean" ? AnswerOptions::Mode::Mean : AnswerOptions::Mode::Affine;
  o.min_fit_samples = p.integer("fit_min_samples");
  o.ridge_px2 = p.number("fit_ridge_px2");
  o.max_condition = p.number("fit_max_condition");
  return o;
}

EpisodeLimits make_limits(const Params& p) {
  return EpisodeLimits{static_cast<int>(p.integer("max_moves")),
                       static_cast<int>(p.integer("max_observations"))};
}

}  // namespace calfree::engine
