#pragma once
// Central finite-difference checker, a problem's derivatives as dense matrices for it, the check of
// a problem's derivatives against it, and random rod configurations and points shared by the
// derivative tests.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <span>
#include <vector>

#include "iss/free_energy.hpp"
#include "iss/problem.hpp"
#include "iss/reference_rod.hpp"
#include "iss/rod.hpp"

namespace iss::test {

// The largest strand whose derivatives the heaviest finite-difference checks take in full. The
// sanitizer suite stops at 21 edges: a 200-edge strand runs the same kernels, and differencing its
// whole vector (hundreds of evaluations per row) took most of those tests' time under the sanitizers.
#ifdef ISS_UNDER_SANITIZERS
inline constexpr int kLargestFdStrand = 21;
#else
inline constexpr int kLargestFdStrand = 200;
#endif

// Relative error of an analytic Jacobian (rows x n, dense row-major) against central differences of
// f: R^n -> R^rows, measured norm-wise: max |J - J_fd| / max(max |J_fd|, floor).
inline double fd_relative_error(const std::function<void(std::span<const double>, std::span<double>)>& f,
                                std::vector<double> x, int rows, const std::vector<double>& J, double h = 1e-6) {
  const int n = static_cast<int>(x.size());
  std::vector<double> fp(rows), fm(rows), Jfd(static_cast<size_t>(rows) * n);
  for (int k = 0; k < n; ++k) {
    const double x0 = x[k];
    const double hk = h * std::max(1.0, std::abs(x0));
    x[k] = x0 + hk;
    f(x, fp);
    x[k] = x0 - hk;
    f(x, fm);
    x[k] = x0;
    for (int r = 0; r < rows; ++r) Jfd[static_cast<size_t>(r) * n + k] = (fp[r] - fm[r]) / (2 * hk);
  }
  double err = 0, scale = 1e-300;
  for (size_t i = 0; i < Jfd.size(); ++i) {
    err = std::max(err, std::abs(J[i] - Jfd[i]));
    scale = std::max(scale, std::abs(Jfd[i]));
  }
  return err / scale;
}

// The constraint Jacobian at x, dense row-major (m x n).
inline std::vector<double> dense_jacobian(Problem& p, const std::vector<double>& x) {
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& s = p.jacobian_structure();
  std::vector<double> v(s.size()), J(static_cast<size_t>(m) * n, 0.0);
  p.jacobian_values(x, v);
  for (size_t k = 0; k < s.size(); ++k) J[static_cast<size_t>(s[k].row) * n + s[k].col] += v[k];
  return J;
}

// Full symmetric Hessian of the Lagrangian `of` f + l^T c at x, dense (n x n), from the
// lower-triangle triplets.
inline std::vector<double> dense_hessian(Problem& p, const std::vector<double>& x, double of,
                                         const std::vector<double>& l) {
  const int n = p.num_variables();
  const auto& s = p.hessian_structure();
  std::vector<double> v(s.size()), H(static_cast<size_t>(n) * n, 0.0);
  p.hessian_values(x, of, l, v);
  for (size_t k = 0; k < s.size(); ++k) {
    H[static_cast<size_t>(s[k].row) * n + s[k].col] += v[k];
    if (s[k].row != s[k].col) H[static_cast<size_t>(s[k].col) * n + s[k].row] += v[k];
  }
  return H;
}

// fd_relative_error of a problem's gradient, of its constraint Jacobian, and of its Hessian of the
// Lagrangian `of` f + l^T c against differences of that Lagrangian's gradient, all at x.
struct DerivativeErrors {
  double gradient = 0, jacobian = 0, lagrangian_hessian = 0;
};

inline DerivativeErrors derivative_errors(Problem& p, const std::vector<double>& x, double of,
                                          const std::vector<double>& l) {
  const int n = p.num_variables(), m = p.num_constraints();
  DerivativeErrors err;
  std::vector<double> g(n);
  p.gradient(x, g);
  const auto energy = [&](std::span<const double> y, std::span<double> o) { o[0] = p.energy(y); };
  err.gradient = fd_relative_error(energy, x, 1, g);
  const auto constraints = [&](std::span<const double> y, std::span<double> c) { p.constraints(y, c); };
  err.jacobian = fd_relative_error(constraints, x, m, dense_jacobian(p, x));
  const auto& s = p.jacobian_structure();
  const auto lagrangian_gradient = [&](std::span<const double> y, std::span<double> out) {
    std::vector<double> gy(n), jv(s.size());
    p.gradient(y, gy);
    p.jacobian_values(y, jv);
    for (int i = 0; i < n; ++i) out[i] = of * gy[i];
    for (size_t k = 0; k < s.size(); ++k) out[s[k].col] += l[s[k].row] * jv[k];
  };
  err.lagrangian_hessian = fd_relative_error(lagrangian_gradient, x, n, dense_hessian(p, x, of, l));
  return err;
}

// Checks that the problem's Hessian structure is a lower triangle (REQUIRE) and that its gradient,
// Jacobian and Hessian of the Lagrangian `of` f + l^T c are within tol of central differences at x.
inline void check_lagrangian_derivatives(Problem& p, const std::vector<double>& x, double of,
                                         const std::vector<double>& l, double tol) {
  for (const auto& e : p.hessian_structure()) REQUIRE(e.row >= e.col);
  const auto err = derivative_errors(p, x, of, l);
  CHECK(err.gradient <= tol);
  CHECK(err.jacobian <= tol);
  CHECK(err.lagrangian_hessian <= tol);
}

// A point near the problem's start: every variable moved by up to amp (uniformly, from `seed`).
inline std::vector<double> near_start(Problem& p, unsigned seed, double amp) {
  std::vector<double> x(p.num_variables());
  p.start_point(x);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-amp, amp);
  for (auto& v : x) v += U(rng);
  return x;
}

// A smooth, non-degenerate random strand: edges near e-bar but not on it (so the tests also cover
// points off the constraint manifold), turning angles up to ~0.6 rad, angles theta varying by up to
// 0.5 rad per edge, and a reference frame that is not aligned with the first edge.
struct RandomRod {
  BishopRod rod;
  std::vector<double> q;
};

inline RandomRod random_rod(int edges, unsigned seed, SectionStiffness k = {3.0, 1.0, 2.0}) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const double eb = 1.0 / edges;
  Vec3 t = Vec3(1.0, 0.3 * U(rng), 0.3 * U(rng)).normalized();
  Vec3 tref = (t + 0.3 * Vec3(U(rng), U(rng), U(rng))).normalized();
  Vec3 dref = tref.cross(Vec3(U(rng), U(rng), 1.0)).normalized();
  RodParameters p{edges, eb, k, tref, dref};
  BishopRod rod(p);
  std::vector<double> q(rod.num_dofs());
  Vec3 x(U(rng), U(rng), U(rng));
  double th = U(rng);
  for (int i = 0; i <= edges; ++i) {
    for (int r = 0; r < 3; ++r) q[3 * i + r] = x[r];
    if (i == edges) break;
    q[rod.theta_dof(i)] = th;
    th += 0.5 * U(rng);
    x += eb * (1.0 + 0.1 * U(rng)) * t;
    t = (t + 0.6 * Vec3(U(rng), U(rng), U(rng))).normalized();
  }
  return {rod, q};
}

// The Bishop rod's vertices moved by up to `amount` e-bar per coordinate (angles kept).
inline std::vector<double> perturbed(const RandomRod& rr, unsigned seed, double amount) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> q = rr.q;
  const double h = amount * rr.rod.parameters().rest_edge_length;
  for (int k = 0; k < 3 * rr.rod.num_vertices(); ++k) q[k] += h * U(rng);
  return q;
}

// A reference-frame rod for the Bishop strand rr, its frames from a Bishop state near (not at) rr.q
// (vertices perturbed by up to 0.15 e-bar, seeded), and its DOFs for rr's geometry at rr.q.
struct ReferenceCase {
  RandomRod rr;
  ReferenceRod rod;
  std::vector<double> q;
};
inline ReferenceCase reference_case(RandomRod rr, unsigned frame_seed) {
  RodState near, at;
  evaluate_state(rr.rod, perturbed(rr, frame_seed, 0.15), near);
  evaluate_state(rr.rod, rr.q, at);
  ReferenceRod rod(rr.rod.parameters(), reference_frames_from_bishop(near));
  const StrandGeometry g = strand_geometry(rr.rod, at);
  std::vector<double> q = dofs_from_geometry(rod, g.vertices, g.directors);
  return {std::move(rr), std::move(rod), std::move(q)};
}

}  // namespace iss::test
