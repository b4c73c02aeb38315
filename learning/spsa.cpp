#include <calfree/learning/spsa.hpp>

#include <cmath>
#include <stdexcept>

namespace calfree {

SpsaGains spsa_gains(const SpsaOptions& o, int k) {
  if (!o.decay) return {o.c_mm, o.alpha};
  const double kk = static_cast<double>(k);
  return {o.c_mm / std::pow(kk + 1.0, kSpsaGammaExponent),
          o.alpha / std::pow(kk + 1.0 + o.decay_A, kSpsaAlphaExponent)};
}

Vec3 draw_sign_vector(Rng& rng) {
  const std::uint64_t bits = rng();
  Vec3 s;
  for (int i = 0; i < 3; ++i) s[i] = ((bits >> i) & 1u) ? 1.0 : -1.0;
  return s;
}

Fields<SpsaKeys> SpsaKeys::fields() {
  using P = SpsaKeys;
  using namespace param;
  return {
      field("c_mm", &P::c_mm, "mm",
            "perturbation c of eq. (3)-(4) (the paper: c = 30); in units of length_unit_mm when "
            "that is not 1",
            1e-3, 1e4),
      field("alpha", &P::alpha, "mm^2/px",
            "gain alpha of eq. (3)-(4) (the paper: alpha = 2.0); in length units^2 per J unit "
            "when length_unit_mm or J_unit_px is not 1",
            1e-6, 1e6),
      field("decay", &P::decay, "",
            "Spall's decaying gains alpha_k = alpha/(k+1+A)^0.602, c_k = c/(k+1)^0.101 (off: the "
            "paper's constant gains)"),
      field("decay_A", &P::decay_A, "", "Spall's stability constant A (with spsa.decay)", 0, 1e6),
      field("max_step_mm", &P::max_step_mm, "mm",
            "largest update |dw_t| of one iteration; 0 = no limit; in units of length_unit_mm "
            "when that is not 1",
            0, 1e5),
      one_of("on_lost", &P::on_lost,
             {{"return", SpsaOptions::OnLost::Return}, {"stop", SpsaOptions::OnLost::Stop}},
             "target lost from a camera during a step: return to the last position where both "
             "cameras saw it and draw a new perturbation, or stop"),
      field("max_lost", &P::max_lost, "",
            "returns after a lost target per episode before it gives up", 0, 1e6),
  };
}

namespace {
constexpr double kArrivedMm = 0.5;  // a streamed goal is reached within this
}

Vec3 StreamingSpsa::go(Phase phase, const Vec3& goal, double now_s) {
  phase_ = phase;
  goal_ = goal;
  since_s_ = now_s;
  return goal;
}

Vec3 StreamingSpsa::do_start(const Vec3& w, double J, double now_s) {
  s_ = draw_sign_vector(rng_);
  w_ = w;
  J_ = J;
  return go(Phase::Perturbed, w + options_.c_mm * s_, now_s);
}

std::optional<Vec3> StreamingSpsa::do_step(const Vec3& tip, double J, double now_s) {
  if (!std::isfinite(J) && phase_ == Phase::Perturbed) return go(Phase::Updated, w_, now_s);
  if ((tip - goal_).norm() > kArrivedMm && now_s - since_s_ < settle_s_) return std::nullopt;
  if (phase_ == Phase::Updated) {
    phase_ = Phase::Idle;
    return std::nullopt;
  }
  Vec3 dw = -options_.alpha * (J - J_) / options_.c_mm * s_;
  if (options_.max_step_mm > 0 && dw.norm() > options_.max_step_mm)
    dw *= options_.max_step_mm / dw.norm();
  return go(Phase::Updated, w_ + dw, now_s);
}

std::string missing_markers(const View& view) {
  std::string out;
  for (const std::string& m : unseen_markers(view.obs)) out += (out.empty() ? "" : "; ") + m;
  return out;
}

SpsaResult run_spsa(Environment& env, Rng& rng, const SpsaOptions& o) {
  SpsaResult r;
  const View& start = env.last();
  if (!start.complete)
    throw std::logic_error("run_spsa: the current view must be complete (observe first)");
  Vec3 good_tip = env.tip_mm();  // the last position where both cameras saw the target
  double J = start.J;
  double stop = stop_threshold(start, o.stop_J_px, o.stop_ball);  // for the view J is from

  // back to good_tip after the target left a camera or a move went wrong; false: give up
  auto recover = [&](const std::string& what) -> bool {
    ++r.lost;
    if (o.on_lost == SpsaOptions::OnLost::Stop) {
      r.message = what;
      return false;
    }
    env.move_by(good_tip - env.tip_mm());
    const View& back = env.observe("return");
    if (!back.complete) {
      r.message = what + "; after returning still not seen: " + missing_markers(back);
      return false;
    }
    good_tip = env.tip_mm();
    J = back.J;
    stop = stop_threshold(back, o.stop_J_px, o.stop_ball);
    if (r.lost > o.max_lost) {
      r.message = what + " (" + std::to_string(r.lost) + " times; giving up)";
      return false;
    }
    return true;
  };

  while (true) {
    if (J < stop) {
      r.converged = true;
      break;
    }
    if (r.iterations >= o.max_iterations) {
      r.message = "not converged after " + std::to_string(o.max_iterations) +
                  " iterations (J = " + std::to_string(J) + " px)";
      break;
    }
    ++r.iterations;
    SpsaIteration it;
    const SpsaGains g = spsa_gains(o, r.updates);
    it.c_mm = g.c_mm;
    it.alpha = g.alpha;
    it.J = J;
    it.s = draw_sign_vector(rng);

    // perturbation: move by c s_t and measure J(w_t + c s_t)
    const Vec3 perturbation = g.c_mm * it.s;
    const MoveResult pm = env.move_by(perturbation);
    const View& pv = env.observe("perturb");
    if (!pv.complete || pm.status != MoveStatus::Reached) {
      it.lost = true;
      r.log.push_back(it);
      const std::string what = !pv.complete
                                   ? "not seen during a perturbation: " + missing_markers(pv)
                                   : std::string("perturbation move ") + to_string(pm.status) +
                                         (pm.message.empty() ? "" : ": " + pm.message);
      if (!recover(what)) break;
      continue;
    }
    it.J_perturbed = pv.J;

    // update, eq. (3)-(4): dw_t from the two measurements, then undo the perturbation
    Vec3 step = -g.alpha * (pv.J - J) / g.c_mm * it.s;
    if (o.max_step_mm > 0 && step.norm() > o.max_step_mm) step *= o.max_step_mm / step.norm();
    it.step_mm = step;
    env.move_by(step - perturbation);
    const View* nv = &env.observe("update");
    // an update that lost the target: the same direction, half as far (at most twice), straight
    // from where it led; a step past the border or behind the ball would be drawn again
    for (int h = 0;
         h < kSpsaStepHalvings && !nv->complete && o.on_lost == SpsaOptions::OnLost::Return; ++h) {
      step *= 0.5;
      env.move_by(-step);
      it.step_mm = step;
      nv = &env.observe("update");
    }
    if (!nv->complete) {
      it.lost = true;
      r.log.push_back(it);
      if (!recover("not seen after an update: " + missing_markers(*nv))) break;
      continue;
    }
    it.J_next = nv->J;
    r.log.push_back(it);
    ++r.updates;
    good_tip = env.tip_mm();
    J = nv->J;
    stop = stop_threshold(*nv, o.stop_J_px, o.stop_ball);
  }
  r.final_J = env.last().complete ? env.last().J : std::numeric_limits<double>::quiet_NaN();
  return r;
}

}  // namespace calfree
