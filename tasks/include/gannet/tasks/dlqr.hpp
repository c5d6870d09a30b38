#pragma once
// Discrete-time infinite-horizon LQR (MATLAB's dlqr) with Eigen only: the discrete algebraic
// Riccati equation P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q solved by the structure-preserving
// doubling algorithm (Chu, Fan & Lin 2005), which converges quadratically, and
// K = (R + BᵀPB)⁻¹ BᵀPA so that u = −K x minimises Σ xᵀQx + uᵀRu. For configuration time:
// fixed-size, no allocation, but O(N³ log) work — not for the real-time loop.

#include <cmath>

#include <Eigen/Dense>

#include "gannet/math/types.hpp"

namespace gannet::tasks {

template <int N, int M>
struct DlqrResult {
  math::Mat<M, N> gain = math::Mat<M, N>::Zero();  ///< K
  math::Mat<N, N> riccati = math::Mat<N, N>::Zero();  ///< P
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;  ///< ‖DARE(P)‖_F / max(1, ‖P‖_F)
};

/// Solves the DARE for (A, B, Q, R); Q ⪰ 0, R ≻ 0, (A, B) stabilisable, (A, Q^½) detectable.
/// `converged` is false if the doubling did not settle within `max_iterations` or the result
/// is not finite (then do not use the gain).
template <int N, int M>
DlqrResult<N, M> solve_dlqr(const math::Mat<N, N>& a, const math::Mat<N, M>& b, const math::Mat<N, N>& q,
                            const math::Mat<M, M>& r, int max_iterations = 60, double tolerance = 1e-13) noexcept {
  using MatN = math::Mat<N, N>;
  DlqrResult<N, M> out;
  const MatN eye = MatN::Identity();
  MatN ak = a;
  MatN gk = b * r.ldlt().solve(b.transpose());
  MatN hk = q;
  for (int k = 0; k < max_iterations; ++k) {
    const Eigen::PartialPivLU<MatN> w(eye + gk * hk);
    const MatN w_a = w.solve(ak);         // (I + G H)⁻¹ A
    const MatN w_g = w.solve(gk);         // (I + G H)⁻¹ G
    const MatN h_next = hk + ak.transpose() * hk * w_a;
    const MatN g_next = gk + ak * w_g * ak.transpose();
    const MatN a_next = ak * w_a;
    const double change = (h_next - hk).norm() / std::max(1.0, h_next.norm());
    hk = 0.5 * (h_next + h_next.transpose());
    gk = 0.5 * (g_next + g_next.transpose());
    ak = a_next;
    out.iterations = k + 1;
    if (change < tolerance) {
      out.converged = true;
      break;
    }
  }
  const MatN& p = hk;
  const math::Mat<M, M> s = r + b.transpose() * p * b;
  out.gain = s.ldlt().solve(b.transpose() * p * a);
  out.riccati = p;
  const MatN dare = a.transpose() * p * a - a.transpose() * p * b * out.gain - p + q;
  out.residual = dare.norm() / std::max(1.0, p.norm());
  if (!out.gain.allFinite() || !p.allFinite()) out.converged = false;
  return out;
}

/// Zero-order-hold discretisation of the 3-axis double integrator ẍ = u (seed 002 eq. 3.12):
/// x = [position; velocity], F = [I, T I; 0, I], H = [T²/2 I; T I] (MATLAB c2d).
inline void double_integrator_3d(double period_s, math::Mat<6, 6>& f, math::Mat<6, 3>& h) noexcept {
  f.setIdentity();
  f.topRightCorner<3, 3>() = period_s * math::Mat3::Identity();
  h.topRows<3>() = 0.5 * period_s * period_s * math::Mat3::Identity();
  h.bottomRows<3>() = period_s * math::Mat3::Identity();
}

}  // namespace gannet::tasks
