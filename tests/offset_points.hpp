#pragma once
// Points moved off a solution along the constraints, by a chosen energy: the verdict's stationarity
// tests (test_verdict_stationarity.cpp) must refuse every one of them.
#include <Eigen/Core>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "iss/kkt_system.hpp"
#include "iss/problem.hpp"

namespace iss::test {

// Gauss-Newton steps onto c(x) = cl with the least-norm correction, until the violation is below tol.
inline bool restore_feasibility(Problem& p, std::vector<double>& x, double tol = 1e-13, int steps = 8) {
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& js = p.jacobian_structure();
  static const std::vector<SparsityEntry> no_hessian;
  KktSystem kkt(n, m, no_hessian, js);
  std::vector<double> c(m), cl(m), cu(m), a(js.size());
  p.constraint_bounds(cl, cu);
  for (int it = 0; it < steps; ++it) {
    p.constraints(x, c);
    double viol = 0;
    for (int k = 0; k < m; ++k) viol = std::max(viol, std::abs(c[k] - cl[k]));
    if (viol <= tol) return true;
    p.jacobian_values(x, a);
    double amax = 1e-300;
    for (double v : a) amax = std::max(amax, std::abs(v));
    kkt.assemble(nullptr, a.data(), 0.0, 1e-10 * amax * amax);
    int pos = 0, neg = 0;
    if (!kkt.factorize(pos, neg)) return false;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m);
    for (int k = 0; k < m; ++k) rhs[n + k] = -(c[k] - cl[k]);
    bool exact = false;
    const Eigen::VectorXd s = kkt.solve(rhs, 1e-14, exact);
    for (int i = 0; i < n; ++i) x[i] += s[i];
  }
  p.constraints(x, c);
  double viol = 0;
  for (int k = 0; k < m; ++k) viol = std::max(viol, std::abs(c[k] - cl[k]));
  return viol <= tol;
}

// The projection of w onto the null space of the Jacobian at x (least-norm change).
inline std::vector<double> tangent_direction(Problem& p, const std::vector<double>& x, const std::vector<double>& w) {
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& js = p.jacobian_structure();
  static const std::vector<SparsityEntry> no_hessian;
  KktSystem kkt(n, m, no_hessian, js);
  std::vector<double> a(js.size());
  p.jacobian_values(x, a);
  double amax = 1e-300;
  for (double v : a) amax = std::max(amax, std::abs(v));
  kkt.assemble(nullptr, a.data(), 0.0, 1e-10 * amax * amax);
  int pos = 0, neg = 0;
  if (!kkt.factorize(pos, neg)) throw std::runtime_error("tangent_direction: factorisation failed");
  // [I A^T; A 0] [v; l] = [w; 0]: v = w - A^T l with A v = 0.
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m);
  for (int i = 0; i < n; ++i) rhs[i] = w[i];
  bool exact = false;
  const Eigen::VectorXd s = kkt.solve(rhs, 1e-14, exact);
  return std::vector<double>(s.data(), s.data() + n);
}

// x* + t v projected back onto the constraints, with t chosen so that the energy rises by
// `relative_rise` times |E(x*)| (to within a few per cent). Returns the point.
inline std::vector<double> offset_by_energy(Problem& p, const std::vector<double>& xs, const std::vector<double>& v,
                                            double relative_rise) {
  const double E0 = p.energy(xs), target = relative_rise * std::abs(E0);
  double vmax = 0;
  for (double vi : v) vmax = std::max(vmax, std::abs(vi));
  double xmax = 1e-300;
  for (double xi : xs) xmax = std::max(xmax, std::abs(xi));
  auto at = [&](double t) {
    std::vector<double> x = xs;
    for (size_t i = 0; i < x.size(); ++i) x[i] += t * v[i];
    if (!restore_feasibility(p, x)) throw std::runtime_error("offset_by_energy: could not restore feasibility");
    return x;
  };
  // The rise is quadratic in t: a probe and two corrections.
  double t = 1e-4 * xmax / vmax;
  std::vector<double> x;
  for (int it = 0; it < 6; ++it) {
    x = at(t);
    const double rise = p.energy(x) - E0;
    if (!(rise > 0)) {
      t *= 4;
      continue;
    }
    if (std::abs(rise / target - 1) < 0.02) break;
    t *= std::sqrt(target / rise);
  }
  return x;
}

// A smooth direction: on every variable the same few sine modes with random amplitudes, ordered by
// the variable's index (which follows the strands), so that the direction is a long-wave
// displacement, the kind whose energy is small for its gradient. white: independent random values.
inline std::vector<double> trial_direction(int n, unsigned seed, bool smooth) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> w(n);
  if (!smooth) {
    for (auto& v : w) v = U(rng);
    return w;
  }
  const double a1 = U(rng), a2 = U(rng), a3 = U(rng);
  for (int i = 0; i < n; ++i) {
    const double s = (i + 0.5) / n * 3.14159265358979;
    // Components cycle with period 3 (edge vectors): give each its own phase.
    const double ph = (i % 3) * 0.7;
    w[i] = a1 * std::sin(s + ph) + a2 * std::sin(2 * s + ph) + a3 * std::sin(3 * s + ph);
  }
  return w;
}

}  // namespace iss::test
