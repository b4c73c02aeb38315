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
    const View& nv = env.observe("update");
    if (!nv.complete) {
      it.lost = true;
      r.log.push_back(it);
      if (!recover("not seen after an update: " + missing_markers(nv))) break;
      continue;
    }
    it.J_next = nv.J;
    r.log.push_back(it);
    ++r.updates;
    good_tip = env.tip_mm();
    J = nv.J;
    stop = stop_threshold(nv, o.stop_J_px, o.stop_ball);
  }
  r.final_J = env.last().complete ? env.last().J : std::numeric_limits<double>::quiet_NaN();
  return r;
}

}  // namespace calfree
