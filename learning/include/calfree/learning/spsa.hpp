// Distance optimisation by simultaneous perturbation: the paper's recursion, eq. (2)-(4), run on
// the arm through the Environment (the only way it observes and moves).
//
// One iteration t, from the tip position w_t with the measured J(w_t):
//   draw s_t in {+1, -1}^3 (each element from one bit of the episode Rng),
//   move by c s_t and observe J(w_t + c s_t),
//   move by q_t = -alpha (J(w_t + c s_t) - J(w_t)) / c * s_t - c s_t       (eq. 4)
//   (the last term undoes the perturbation, so the tip lands on w_{t+1} = w_t + dw_t, eq. 2-3),
//   observe J(w_{t+1}).
// It stops when J < the end condition (converged; stop_threshold(), environment.hpp) or after
// max_iterations iterations.
//
// Units: the tip moves in mm and J is in px, so c is in mm and alpha in mm^2/px: the gradient
// estimate (J+ - J)/c is px/mm and alpha times it is a step in mm. The paper gives c = 30,
// alpha = 2.0 and J < 500 in its arm's and image processor's units; the learner keys
// J_unit_px and length_unit_mm state those units and spsa_options() (reaching.hpp) converts them to
// the px and mm of these options (configs/paper.yaml, docs/paper.md).
//
// Options beyond the paper, each off unless set:
// - decay: Spall's gains a_k = alpha / (k + 1 + A)^0.602 and c_k = c / (k + 1)^0.101, k the
//   number of updates made so far (alpha and c are then Spall's a and c).
// - max_step_mm: the update dw_t (eq. 3) is shortened to at most this length, direction kept.
// - on_lost: when the target leaves a camera's view (the observation is not complete) or a move
//   does not go as commanded (clamped, unreachable, ...), `return` moves back to the last
//   position where both cameras saw it and draws a new perturbation (at most max_lost times);
//   `stop` ends the run there.
#pragma once

#include <calfree/environment.hpp>
#include <calfree/learner.hpp>
#include <calfree/params.hpp>
#include <calfree/types.hpp>

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace calfree {

// The fixed end condition every learner defaults to (learner.stop_J): J < 50 px. One
// definition: SpsaOptions, BroydenOptions and EndCondition (reaching.hpp) take it.
inline constexpr double kDefaultStopJPx = 50;

// With on_lost = return, an update that loses the target is halved up to this many times,
// straight from where it led, before the run goes back to the last position where both cameras
// saw it (the cameras see a ball the image border cuts while its centre is inside, so that
// position is often at the border, and a step past it would be drawn again).
inline constexpr int kSpsaStepHalvings = 2;

// Defaults here are the paper's gains; the learners' tuned defaults are SpsaKeys' (below).
struct SpsaOptions {
  double c_mm = 30;                    // perturbation c, mm
  double alpha = 2.0;                  // gain alpha, mm^2/px
  double stop_J_px = kDefaultStopJPx;  // converged when J < stop_J, px
  double stop_ball = 0;      // > 0: converged when J < stop_ball (r_A + r_B) instead (see below)
  int max_iterations = 100;  // iterations (each: a perturbation move and an update move)
  bool decay = false;        // Spall's decaying gains
  double decay_A = 10;       // Spall's stability constant A (about 10 % of the iterations)
  double max_step_mm = 0;    // largest update |dw_t|, mm; 0: no limit
  enum class OnLost { Return, Stop } on_lost = OnLost::Return;
  int max_lost = 40;  // lost-target returns per run before it gives up
};

// The learner keys spsa.* (learners spsa and neighbour_spsa), in the units of the learner's
// length_unit_mm and J_unit_px (reaching.hpp's spsa_options() gives the SpsaOptions in mm and px).
// The defaults are tuned for the simulated arms (reaching.hpp says on which rig and how).
struct SpsaKeys {
  double c_mm = 7;
  double alpha = 200;
  bool decay = false;
  double decay_A = 10;
  double max_step_mm = 30;
  SpsaOptions::OnLost on_lost = SpsaOptions::OnLost::Return;
  int max_lost = 40;
  static Fields<SpsaKeys> fields();
};

// Spall's exponents.
inline constexpr double kSpsaAlphaExponent = 0.602;
inline constexpr double kSpsaGammaExponent = 0.101;

// The gains of update k (0-based): (c_k, alpha_k). Constant unless options.decay.
struct SpsaGains {
  double c_mm;
  double alpha;
};
SpsaGains spsa_gains(const SpsaOptions& options, int k);

// s in {+1, -1}^3 from one draw of rng: bit i of the draw gives element i. (mt19937_64 is exactly
// specified, so the sequence is the same on every platform, unlike std::bernoulli_distribution.)
Vec3 draw_sign_vector(Rng& rng);

struct SpsaIteration {
  Vec3 s = Vec3::Zero();  // sign vector
  double c_mm = 0, alpha = 0;
  double J = 0;                                                   // J(w_t), px
  double J_perturbed = std::numeric_limits<double>::quiet_NaN();  // J(w_t + c s_t), px
  double J_next = std::numeric_limits<double>::quiet_NaN();       // J(w_{t+1}), px
  Vec3 step_mm = Vec3::Zero();                                    // dw_t after the max_step limit
  bool lost = false;  // the perturbed or updated view was incomplete (or the move failed)
};

struct SpsaResult {
  bool converged = false;
  double final_J = std::numeric_limits<double>::quiet_NaN();  // J at the end, px
  int iterations = 0;   // iterations started (lost ones included)
  int updates = 0;      // iterations that reached w_{t+1}
  int lost = 0;         // returns to the last good position
  std::string message;  // why it stopped without converging
  std::vector<SpsaIteration> log;
};

// Runs the recursion from the current position. Precondition: env.last() is a complete view
// taken at the current position (the caller observed there). Throws only EpisodeStopped (from
// env: budget spent, robot fault). A target lost with on_lost = stop, or more than max_lost
// times, ends the run unconverged with a message.
SpsaResult run_spsa(Environment& env, Rng& rng, const SpsaOptions& options);

// The one-sided SPSA iteration above, stepped one control cycle at a time for the tracking loop
// (the learners' StreamingOptimiser): from w with J(w), stream the goal w + c s; once the arm is
// there (or settle_s is over) take J(w + c s) and stream w + dw, dw = -alpha (J(w + c s) - J(w))
// / c s, shortened to max_step_mm; once the arm is there the iteration is over. A view lost
// during the perturbation abandons the iteration and streams w again. Only c_mm, alpha and
// max_step_mm of the options are used.
class StreamingSpsa final : public StreamingOptimiser {
 public:
  StreamingSpsa(const SpsaOptions& options, std::uint64_t seed, double settle_s)
      : options_(options), rng_(seed), settle_s_(settle_s) {}

 protected:
  bool do_busy() const override { return phase_ != Phase::Idle; }
  Vec3 do_start(const Vec3& tip_mm, double J, double now_s) override;
  std::optional<Vec3> do_step(const Vec3& tip_mm, double J, double now_s) override;

 private:
  enum class Phase { Idle, Perturbed, Updated };
  Vec3 go(Phase phase, const Vec3& goal, double now_s);

  SpsaOptions options_;
  Rng rng_;
  double settle_s_;
  Phase phase_ = Phase::Idle;
  Vec3 s_ = Vec3::Zero(), w_ = Vec3::Zero(), goal_ = Vec3::Zero();
  double J_ = 0, since_s_ = 0;
};

// What `view` does not see and why, for messages: unseen_markers() joined by "; ", e.g. "target
// in camera A hidden behind the tool (22 % of it in view)"; empty if complete.
std::string missing_markers(const View& view);

}  // namespace calfree
