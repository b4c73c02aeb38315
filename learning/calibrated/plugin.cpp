// The `calibrated` learner plugin: what a perfectly calibrated stereo system does, as the upper
// bound in `calfree compare`. Simulation only: it reads the true camera models and the mount pose
// (Environment::true_rig(), true_scene()), which calfree's own learners never do.
//
// Each move: triangulate the tip marker and the ball from their detections in A and B (the
// midpoint of the two viewing rays' closest points), then move the tip to standoff_mm short of
// the ball's centre on the bisector of the cameras' views of the ball: in front of it, lined up
// with it in both images (J below the end condition). Where the marker then hides the ball from
// a camera, the oracle backs off toward the cameras to twice the standoff. Stops when J meets the
// end condition or after max_iterations moves. Returns no samples: it teaches the database nothing.
//
// Config keys: stop_J, J_unit_px, stop_ball (EndCondition, learning/reaching.cpp); max_iterations
// [10] moves, standoff_mm [15] mm (CalibratedParameters below).
#include <calfree/learning/reaching.hpp>
#include <calfree/plugin.hpp>
#include <calfree/scene.hpp>

#include <algorithm>
#include <limits>
#include <optional>

namespace calfree {
namespace {

// The world point nearest both viewing rays of pixel px_a in camera A and px_b in camera B.
std::optional<Vec3> triangulate(const CameraRig& rig, const Pose& mount, const Vec2& px_a,
                                const Vec2& px_b) {
  Vec3 origin[2], dir[2];
  const Vec2 px[2] = {px_a, px_b};
  for (int c = 0; c < 2; ++c) {
    const CameraModel& cam = rig.cameras[c];
    const Pose pose = mount * cam.mount;  // camera frame: x right, y down, z forward
    const double f = cam.focal_px();
    const Vec3 ray((px[c].x() - 0.5 * cam.width) / f, (px[c].y() - 0.5 * cam.height) / f, 1);
    origin[c] = pose.translation();
    dir[c] = (pose.linear() * ray).normalized();
  }
  // closest points o0 + s d0 and o1 + t d1
  const Vec3 w = origin[0] - origin[1];
  const double b = dir[0].dot(dir[1]), d = dir[0].dot(w), e = dir[1].dot(w);
  const double den = 1 - b * b;
  if (!(den > 1e-9)) return std::nullopt;  // parallel rays
  const double s = (b * e - d) / den, t = (e - b * d) / den;
  return 0.5 * (origin[0] + s * dir[0] + origin[1] + t * dir[1]);
}

struct CalibratedParameters {
  EndCondition end;
  int max_iterations = 10;
  double standoff_mm = 15;
  static Fields<CalibratedParameters> fields() {
    using P = CalibratedParameters;
    using namespace param;
    return list<P>(group("", &P::end, EndCondition::fields()),
                   field("max_iterations", &P::max_iterations, "", "moves per episode", 1, 1e6),
                   field("standoff_mm", &P::standoff_mm, "mm",
                         "how far short of the ball's centre the tip is sent, toward the cameras "
                         "(halved after a move that did not end the episode, doubled after one "
                         "that lost the view)",
                         0, 1e4));
  }
};

class CalibratedOracle final : public Learner {
 public:
  using Parameters = CalibratedParameters;
  explicit CalibratedOracle(const Params& p) : p_(load<Parameters>(p)) {}

 protected:
  EpisodeResult do_run(Environment& env, const Database&, Rng&) override {
    SimScene* scene = env.true_scene();
    if (!scene)
      throw ConfigError(
          "learner 'calibrated' needs a simulated robot: it stands for a calibrated system and "
          "reads the true cameras, which only a simulation has");
    const EpisodeScope scope(env);
    EpisodeResult res;
    res.pattern = Pattern::Cold;
    const int moves0 = env.moves(), max_moves_ = p_.max_iterations;
    const double standoff_mm_ = p_.standoff_mm;
    auto finish = [&] { return scope.finish(res); };
    const View* v = &env.observe("start");
    double standoff = standoff_mm_;
    Vec3 last_move = Vec3::Zero();
    Vec3 toward_ball = Vec3::UnitX();  // the cameras' mean view direction of the ball
    for (;;) {
      if (!v->complete) {
        // the marker hides the ball (or the ball the marker) from a camera: back off toward the
        // cameras, to twice the standoff (one move)
        if (last_move.norm() < 1e-6 || env.moves() - moves0 >= max_moves_) {
          res.message = "not seen: " + missing_markers(*v);
          return finish();
        }
        const double further = std::max(standoff, standoff_mm_);
        last_move = -further * toward_ball;
        standoff = 2 * further;
        env.move_by(last_move);
        v = &env.observe("back off");
        continue;
      }
      if (p_.end.met(*v)) {
        res.success = true;
        return finish();
      }
      if (env.moves() - moves0 >= max_moves_) {
        res.message =
            "J = " + std::to_string(v->J) + " px after " + std::to_string(max_moves_) + " moves";
        return finish();
      }
      const Pose mount = scene->mount_pose();
      const auto& a = v->obs.cameras[0];
      const auto& b = v->obs.cameras[1];
      const auto tip = triangulate(env.true_rig(), mount, a.tip.px, b.tip.px);
      const auto ball = triangulate(env.true_rig(), mount, a.target.px, b.target.px);
      if (!tip || !ball) {
        res.message = "the viewing rays are parallel; cannot triangulate";
        return finish();
      }
      // the goal: standoff short of the ball on the bisector of the two cameras' views of it,
      // where the marker lines up with the ball in both images at once (the cameras ride with
      // the tip, so they keep their view directions)
      Vec3 view = Vec3::Zero();
      for (const CameraModel& cam : env.true_rig().cameras)
        view += (*ball - (mount * cam.mount).translation()).normalized();
      toward_ball = view.normalized();
      const Vec3 goal = *ball - standoff * toward_ball;
      const Vec3 move = goal - *tip;
      env.move_by(move);
      last_move = move;
      standoff /= 2;
      v = &env.observe("calibrated");
    }
  }

 private:
  Parameters p_;
};

}  // namespace
}  // namespace calfree

CALFREE_REGISTER_LEARNER(calfree::CalibratedOracle, "calibrated", "1.0.0",
                         "oracle with the true cameras (simulation only): triangulates the tip and "
                         "the ball and moves by the difference; the bound a calibrated system "
                         "reaches")
