// Uncalibrated visual servoing with Broyden's Jacobian update (Jagersand 1997; Piepmeier 2004:
// the family of the paper's ref. [7]), run on the arm through the Environment like SPSA.
//
// The state is f, the image offsets target minus tip in A and B (px, 4 values), and the model
// a 4 x 3 Jacobian A = df/dx of them with respect to the tip move x (mm, base frame):
//   - A starts from three exploratory moves of probe_mm along x, y and z (each column the
//     change of f over the move), or from the database (jacobian_from_database()): the local
//     affine model d = a + B p of the start key's cell gives A = -B^+ (moving by dx changes the
//     deviation to the goal by -dx);
//   - each step is damped Gauss-Newton, dx = -(A^T A + lambda I)^-1 A^T f with lambda = damping
//     times the mean diagonal of A^T A, shortened to the trust radius;
//   - after every move with both cameras seeing the target, Broyden's rank-one update
//     A += (df - A dx) dx^T / |dx|^2;
//   - a step that makes J worse is taken back (a move to the last best position) and halves the
//     trust radius; a step that improves J grows it by half again, up to trust_mm; a step that
//     loses the target from a camera is taken back and halves it (at most max_lost times).
// It stops when J meets the end condition (stop_threshold(), as SPSA) or after max_iterations
// moves of its own (probes, steps and returns).
#pragma once

#include <calfree/database.hpp>
#include <calfree/environment.hpp>
#include <calfree/learning/spsa.hpp>
#include <calfree/params.hpp>

#include <optional>
#include <string>

namespace calfree {

using ImageJacobian = Eigen::Matrix<double, 4, 3>;  // d offsets (px) / d tip move (mm)

struct BroydenOptions {
  double stop_J_px = kDefaultStopJPx;  // converged when J < stop_J, px
  double stop_ball = 0;                // > 0: converged when J < stop_ball (r_A + r_B) instead
  int max_iterations = 100;            // moves (probes, steps, returns)
  double probe_mm = 10;                // length of each exploratory move, mm
  double trust_mm = 40;                // largest step, mm
  double damping = 0.05;               // lambda over the mean diagonal of A^T A
  int max_lost = 20;                   // steps that lose the target before it gives up
};

// The learner keys broyden.* (learners broyden and neighbour_spsa with optimiser: broyden), in
// the units of the learner's length_unit_mm (reaching.hpp's broyden_options() gives mm).
struct BroydenKeys {
  enum class Init { Probe, Database } init = Init::Probe;
  double probe_mm = BroydenOptions{}.probe_mm;
  double trust_mm = BroydenOptions{}.trust_mm;
  double damping = BroydenOptions{}.damping;
  int max_lost = BroydenOptions{}.max_lost;
  static Fields<BroydenKeys> fields();
};

struct BroydenResult {
  bool converged = false;
  bool seeded = false;  // the Jacobian came from the database, not from probes
  int moves = 0;
  std::string message;  // why it did not converge
};

// Runs from the current position; env.last() must be a complete view. Throws only EpisodeStopped.
BroydenResult run_broyden(Environment& env, const BroydenOptions& options,
                          const std::optional<ImageJacobian>& initial = std::nullopt);

// The Jacobian the database's affine model implies at `view` (its answer for the view's key
// within `window`, cells pooled as Database::answer pools): nullopt where a cell mean answers
// (no affine fit) or the slopes are degenerate.
std::optional<ImageJacobian> jacobian_from_database(const Database& db, const View& view,
                                                    int window);

}  // namespace calfree
