#include "ik.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace calfree::bullet_pa10 {

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

namespace {
Vec3 rotation_vector(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}
Vec3 clamp_norm(const Vec3& v, double max) {
  const double n = v.norm();
  return n > max ? Vec3(v * (max / n)) : v;
}
}  // namespace

Ik::Ik(const Chain& chain, IkOptions options) : chain_(chain), opt_(options) {
  const int n = chain.dof();
  lo_.resize(n);
  hi_.resize(n);
  for (int j = 0; j < n; ++j) {
    const auto& jt = chain.joints()[j];
    // the margin never takes more than a quarter of the range
    const double m = std::min(opt_.limit_margin_rad, 0.25 * (jt.upper - jt.lower));
    lo_[j] = jt.lower + m;
    hi_[j] = jt.upper - m;
  }
}

IkResult Ik::solve(const Eigen::VectorXd& q0, const Pose& goal, const Eigen::VectorXd& comfort) {
  const int n = chain_.dof();
  const int m = opt_.hold_orientation ? 6 : 3;
  const double w = opt_.orientation_weight_m;
  const double eps2 = opt_.singular_m * opt_.singular_m;
  const double lam2max = opt_.damping_m * opt_.damping_m;

  IkResult r;
  r.q = q0.cwiseMax(lo_).cwiseMin(hi_);
  Eigen::VectorXd& q = r.q;
  Pose tip;
  J_.resize(m, n);
  e_.resize(m);
  Eigen::VectorXd dq(n), fixed(n), g(n), er(m);
  std::vector<bool> active(n);
  double best = std::numeric_limits<double>::infinity();
  int best_it = 0;

  for (int it = 0;; ++it) {
    chain_.tip_jacobian(q, bodies_, tip, J6_);
    const Vec3 ep = goal.translation() - tip.translation();
    const Vec3 eo = rotation_vector(goal.linear() * tip.linear().transpose());
    r.position_error_m = ep.norm();
    r.orientation_error_rad = eo.norm();
    r.iterations = it;
    if (r.position_error_m < opt_.tolerance_m &&
        (!opt_.hold_orientation || r.orientation_error_rad < opt_.tolerance_rad)) {
      r.ok = true;
      return r;
    }
    if (it == opt_.max_iterations) return r;
    // stalled (a goal out of reach or against the limits): no new best by 0.1 % for 15
    // iterations; a slow but real convergence near a singularity improves far faster
    const double err = r.position_error_m + w * r.orientation_error_rad;
    if (err < 0.999 * best) {
      best = err;
      best_it = it;
    } else if (it - best_it >= 15) {
      return r;
    }

    J_.topRows<3>() = J6_.topRows<3>();
    e_.head<3>() = clamp_norm(ep, opt_.max_step_m);
    if (m == 6) {
      J_.bottomRows<3>() = w * J6_.bottomRows<3>();
      e_.tail<3>() = w * clamp_norm(eo, opt_.max_step_rad);
    }
    // The posture pull moves a finite step along the null space, which bends the task by a
    // second-order amount; near the goal it is switched off so the last steps converge fast.
    const bool posture =
        it == 0 || r.position_error_m + w * r.orientation_error_rad > opt_.posture_until_m;
    if (posture)
      g = opt_.posture_gain * (comfort - q);
    else
      g.setZero();
    std::fill(active.begin(), active.end(), true);
    fixed.setZero();
    for (int pass = 0; pass <= n; ++pass) {
      Ja_ = J_;
      er = e_;
      for (int j = 0; j < n; ++j)
        if (!active[j]) {
          er -= J_.col(j) * fixed[j];
          Ja_.col(j).setZero();
        }
      const Eigen::MatrixXd A = Ja_ * Ja_.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
      const double s2min = std::max(0.0, es.eigenvalues().minCoeff());
      const double lam2 = s2min < eps2 ? lam2max * (1.0 - s2min / eps2) : 0.0;
      const Eigen::VectorXd inv =
          (es.eigenvalues().array().max(0.0) + lam2).max(1e-300).inverse().matrix();
      const Eigen::MatrixXd Minv =
          es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
      const Eigen::MatrixXd JtM = Ja_.transpose() * Minv;  // damped pseudo-inverse
      dq = JtM * er;
      // Exact projector onto the null space of the active joints (not the damped one, which
      // would leak the posture pull into the task along weak directions and stall it there).
      Eigen::MatrixXd N = Eigen::MatrixXd::Zero(n, n);
      const double s2cut = 1e-12 * std::max(1.0, es.eigenvalues().maxCoeff());
      for (int i = 0; i < m; ++i) {
        const double s2 = es.eigenvalues()[i];
        if (s2 <= s2cut) continue;
        const Eigen::VectorXd v = Ja_.transpose() * es.eigenvectors().col(i) / std::sqrt(s2);
        N.noalias() -= v * v.transpose();
      }
      for (int j = 0; j < n; ++j) N(j, j) += active[j] ? 1.0 : 0.0;
      for (int j = 0; j < n; ++j)
        if (!active[j]) {
          N.row(j).setZero();
          N.col(j).setZero();
        }
      dq += N * g;
      bool changed = false;
      for (int j = 0; j < n; ++j) {
        if (!active[j]) {
          dq[j] = fixed[j];
          continue;
        }
        const double next = q[j] + dq[j];
        if (next > hi_[j] || next < lo_[j]) {
          active[j] = false;
          fixed[j] = std::clamp(next, lo_[j], hi_[j]) - q[j];
          changed = true;
        }
      }
      if (!changed) break;
    }
    // bound the joint step: near a singularity the damped step can still be large
    const double big = dq.cwiseAbs().maxCoeff();
    if (big > opt_.max_step_joint_rad) dq *= opt_.max_step_joint_rad / big;
    q = (q + dq).cwiseMax(lo_).cwiseMin(hi_);
  }
}

JointTrajectory::JointTrajectory(std::vector<Eigen::VectorXd> waypoints,
                                 const Eigen::VectorXd& weights,
                                 const Eigen::VectorXd& velocity_limits, double speed_fraction,
                                 double accel_rad_s2, double time_step_s)
    : pts_(std::move(waypoints)), dt_(time_step_s) {
  if (pts_.empty()) throw std::invalid_argument("JointTrajectory: no waypoints");
  // s grows with the weighted joint distance; segments without motion take no time
  s_.assign(pts_.size(), 0.0);
  for (std::size_t i = 1; i < pts_.size(); ++i)
    s_[i] = s_[i - 1] + (pts_[i] - pts_[i - 1]).cwiseAbs().dot(weights.cwiseMax(1e-6));
  const double total = s_.back();
  if (!(total > 1e-12)) {
    pts_ = {pts_.back()};
    s_ = {1.0};
    steps_ = 0;
    return;
  }
  for (double& v : s_) v /= total;
  // quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: peak ds/dtau 1.875, peak |d2s/dtau2| 5.7735;
  // on a segment dq/ds is constant, so each joint's speed is |dq/ds| ds/dt
  double T = 0;
  for (std::size_t i = 1; i < pts_.size(); ++i) {
    const double ds = s_[i] - s_[i - 1];
    if (ds <= 0) continue;
    for (int j = 0; j < pts_[i].size(); ++j) {
      const double slope = std::abs(pts_[i][j] - pts_[i - 1][j]) / ds;
      T = std::max(T, 1.875 * slope / (speed_fraction * velocity_limits[j]));
      T = std::max(T, std::sqrt(5.7735 * slope / accel_rad_s2));
    }
  }
  steps_ = std::max(1, static_cast<int>(std::ceil(T / dt_ - 1e-9)));
}

void JointTrajectory::at(int k, Eigen::VectorXd& q, Eigen::VectorXd& qd) const {
  if (steps_ == 0 || k >= steps_) {
    q = pts_.back();
    qd.setZero(q.size());
    return;
  }
  const double T = steps_ * dt_;
  const double tau = static_cast<double>(std::max(k, 0)) / steps_;
  const double t2 = tau * tau, t3 = t2 * tau;
  const double s = t3 * (10 - 15 * tau + 6 * t2);
  const double sdot = 30 * t2 * (1 - 2 * tau + t2) / T;
  // the segment holding s (waypoints are few: a linear search is fine)
  std::size_t i = 1;
  while (i + 1 < pts_.size() && s_[i] < s) ++i;
  const double ds = s_[i] - s_[i - 1];
  const double u = ds > 0 ? std::clamp((s - s_[i - 1]) / ds, 0.0, 1.0) : 1.0;
  q = pts_[i - 1] + u * (pts_[i] - pts_[i - 1]);
  qd = ds > 0 ? Eigen::VectorXd((pts_[i] - pts_[i - 1]) * (sdot / ds))
              : Eigen::VectorXd::Zero(q.size());
}

}  // namespace calfree::bullet_pa10
