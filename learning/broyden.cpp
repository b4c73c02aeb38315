#include <calfree/learning/broyden.hpp>
#include <calfree/learning/spsa.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace calfree {

namespace {

// The smallest trust radius: below it a step is lost in the detector's noise.
constexpr double kMinTrustMm = 1.0;

}  // namespace

std::optional<ImageJacobian> jacobian_from_database(const Database& db, const View& view,
                                                    int window) {
  if (!view.complete) return std::nullopt;
  // the slopes B of the answer's affine model (pooled as Database::answer pools), by differences
  // of its answers at the view's key: exact, as the model is affine in the offsets
  const Vec4 p = view.obs.offsets_px();
  const auto at = db.answer(view.key, p, window);
  if (!at || !at->affine) return std::nullopt;
  Mat34 B;
  for (int i = 0; i < 4; ++i) {
    const auto moved = db.answer(view.key, p + Vec4::Unit(i), window);
    if (!moved || !moved->affine) return std::nullopt;
    B.col(i) = moved->deviation_mm - at->deviation_mm;
  }
  // B dp = -dx for every move dx: A = -B^+ (B has rank 3 where the fit is sound)
  const Eigen::Matrix3d BBt = B * B.transpose();
  Eigen::LDLT<Eigen::Matrix3d> ldlt(BBt);
  if (ldlt.info() != Eigen::Success || !(std::abs(BBt.determinant()) > 1e-12)) return std::nullopt;
  const ImageJacobian A = -B.transpose() * ldlt.solve(Eigen::Matrix3d::Identity());
  if (!A.allFinite()) return std::nullopt;
  return A;
}

Fields<BroydenKeys> BroydenKeys::fields() {
  using P = BroydenKeys;
  using namespace param;
  return {
      one_of("init", &P::init, {{"probe", Init::Probe}, {"database", Init::Database}},
             "where the Jacobian starts: probe (three exploratory moves) or database (the affine "
             "model of the start view's cell; probes where there is none)"),
      field("probe_mm", &P::probe_mm, "mm", "length of each exploratory move", 0.1, 1000),
      field("trust_mm", &P::trust_mm, "mm",
            "largest step (the trust radius halves on a step that makes J worse or loses the "
            "target, and grows back to this)",
            0.1, 10000),
      field("damping", &P::damping, "",
            "Levenberg-Marquardt damping lambda over the mean diagonal of A^T A", 0, 100),
      field("max_lost", &P::max_lost, "",
            "steps that lose the target per episode before it gives up", 0, 1e6),
  };
}

BroydenResult run_broyden(Environment& env, const BroydenOptions& o,
                          const std::optional<ImageJacobian>& initial) {
  BroydenResult res;
  const int moves0 = env.moves();
  auto reached = [&](const View& v) {
    return v.complete && v.J < stop_threshold(v, o.stop_J_px, o.stop_ball);
  };
  auto spent = [&] { return env.moves() - moves0 >= o.max_iterations; };
  auto done = [&](bool converged, std::string why) {
    res.converged = converged;
    res.moves = env.moves() - moves0;
    if (!converged) res.message = std::move(why);
    return res;
  };

  // the best point so far: where both cameras saw the target with the lowest J
  View best = env.last();
  Vec3 best_tip = env.tip_mm();
  if (reached(best)) return done(true, "");
  // back to the best point; false when the target is not seen there (it moved away)
  auto go_back = [&] {
    env.move_by(best_tip - env.tip_mm());
    const View& b = env.observe("return");
    if (!b.complete) return false;
    best = b;
    best_tip = env.tip_mm();
    return true;
  };

  ImageJacobian A = ImageJacobian::Zero();
  if (initial) {
    A = *initial;
    res.seeded = true;
  } else {
    // three probes, each from where the last one ended (a probe that loses the target goes the
    // other way from the best point)
    Eigen::Matrix3d dX;
    Eigen::Matrix<double, 4, 3> dF;
    for (int i = 0; i < 3; ++i) {
      Vec3 from_tip = env.tip_mm();
      Vec4 from_f = env.last().obs.offsets_px();
      bool ok = false;
      for (double sign : {1.0, -1.0}) {
        if (spent()) return done(false, "no convergence within the move budget while probing");
        env.move_by(sign * o.probe_mm * Vec3::Unit(i));
        const View& v = env.observe("probe");
        if (v.complete) {
          dX.col(i) = env.tip_mm() - from_tip;
          dF.col(i) = v.obs.offsets_px() - from_f;
          ok = true;
          if (v.J < best.J) best = v, best_tip = env.tip_mm();
          if (reached(v)) return done(true, "");
          break;
        }
        if (!go_back()) return done(false, "target lost while probing");
        from_tip = env.tip_mm();
        from_f = env.last().obs.offsets_px();
      }
      if (!ok) return done(false, "target lost from a camera along both probes of an axis");
    }
    Eigen::FullPivLU<Eigen::Matrix3d> lu(dX);
    if (!lu.isInvertible()) return done(false, "the probes did not span three directions");
    A = dF * lu.inverse();
    // continue from the best point seen
    if ((env.tip_mm() - best_tip).norm() > 1e-9 && !go_back())
      return done(false, "target lost returning after the probes");
  }

  double trust = o.trust_mm;
  int lost = 0;
  Vec3 tip = env.tip_mm();
  Vec4 f = env.last().obs.offsets_px();
  while (!spent()) {
    const Eigen::Matrix3d H = A.transpose() * A;
    const double lambda = o.damping * std::max(H.trace() / 3, 1e-9);
    Vec3 step = -(H + lambda * Eigen::Matrix3d::Identity()).ldlt().solve(A.transpose() * f);
    if (!step.allFinite()) return done(false, "the Jacobian degenerated");
    if (step.norm() > trust) step *= trust / step.norm();
    env.move_by(step);
    const View& v = env.observe("update");
    const Vec3 dx = env.tip_mm() - tip;
    if (!v.complete) {
      if (++lost > o.max_lost) return done(false, "target lost too often");
      trust = std::max(kMinTrustMm, trust / 2);
      if (!go_back()) return done(false, "target lost and not seen again at the best point");
      tip = env.tip_mm();
      f = env.last().obs.offsets_px();
      continue;
    }
    const Vec4 df = v.obs.offsets_px() - f;
    if (dx.squaredNorm() > 1e-9) A += (df - A * dx) * dx.transpose() / dx.squaredNorm();
    if (reached(v)) return done(true, "");
    if (v.J < best.J) {
      best = v;
      best_tip = env.tip_mm();
      trust = std::min(o.trust_mm, trust * 1.5);
      tip = env.tip_mm();
      f = v.obs.offsets_px();
    } else {
      trust = std::max(kMinTrustMm, trust / 2);
      if (spent()) break;
      if (!go_back()) return done(false, "target lost returning to the best point");
      tip = env.tip_mm();
      f = env.last().obs.offsets_px();
    }
  }
  return done(false, "no convergence in " + std::to_string(o.max_iterations) + " moves");
}

}  // namespace calfree
