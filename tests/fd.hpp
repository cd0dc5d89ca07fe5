#pragma once
// Central finite-difference checker and random rod configurations shared by the derivative tests.
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <span>
#include <vector>

#include "iss/rod.hpp"

namespace iss::test {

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

}  // namespace iss::test
