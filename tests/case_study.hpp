#pragma once
// The paper's case study (shared spec case-study.md) built in code, independent of the scene reader,
// and an independent reference for stage I: the planar discrete elastica in turning angles.
#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <gsl/gsl_sf_ellint.h>

#include "iss/scene.hpp"

namespace iss::test {

inline Scene case_study_scene(const std::string& order = "1>2>3", Vec3 handle = Vec3(0.10, 0.05, 2.00), int edges = 21) {
  Scene sc;
  sc.name = "case-study-test";
  sc.source = "case_study.hpp";
  const double deg = std::numbers::pi / 180.0;
  struct Row { const char* id; double l_init, l_tar, dir; };
  for (const Row& r : {Row{"1", 6.0, 3.9, 0.0}, Row{"2", 5.5, 4.0, 60.0}, Row{"3", 7.5, 5.1, 120.0}}) {
    StrandSpec s;
    s.id = r.id;
    const Vec3 c(std::cos(r.dir * deg), std::sin(r.dir * deg), 0.0);
    s.start = -0.5 * r.l_tar * c;
    s.end = 0.5 * r.l_tar * c;
    s.length = r.l_init;
    s.edges = edges;
    s.twist_start_deg = 0.0;
    s.twist_end_deg = 45.0;
    sc.strands.push_back(s);
  }
  CrossingSpec x;
  x.handle = handle;
  for (char ch : order)
    if (ch != '>') x.order.push_back(std::string(1, ch));
  x.offset = 0.2;
  sc.crossings.push_back(x);
  return sc;
}

// Continuum pinned-pinned elastica (first mode): m solves l_tar / l = 2 E(m) / K(m) - 1 and the
// energy is 8 B K(m) (E(m) - (1 - m) K(m)) / l. GSL's complete integrals take the modulus k = sqrt(m).
inline double continuum_elastica_energy(double B, double l_init, double l_tar) {
  auto K = [](double m) { return gsl_sf_ellint_Kcomp(std::sqrt(m), GSL_PREC_DOUBLE); };
  auto E = [](double m) { return gsl_sf_ellint_Ecomp(std::sqrt(m), GSL_PREC_DOUBLE); };
  double lo = 1e-15, hi = 1.0 - 1e-15;  // 2E/K - 1 falls from 1 to -1 on (0, 1)
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (2 * E(mid) / K(mid) - 1 > l_tar / l_init ? lo : hi) = mid;
  }
  const double m = 0.5 * (lo + hi);
  return 8 * B * K(m) * (E(m) - (1 - m) * K(m)) / l_init;
}

// The planar discrete elastica of docs/model.md (stage I) in its own coordinates: edge angles
// a_0 .. a_{n-1} in the vertical plane, turning angles phi_i = a_i - a_{i-1}, energy
// sum 2 B2 tan^2(phi_i / 2) / e-bar, and the span constraints e-bar sum cos a_j = l_tar,
// e-bar sum sin a_j = 0. Solved by Newton on the Lagrange system from a symmetric upward arch, to
// machine precision. Returns the edge angles.
struct PlanarElastica {
  Eigen::VectorXd angles;
  double energy = 0;
  int iterations = 0;
  double residual = 0;
};

inline PlanarElastica planar_elastica(int n, double B2, double l_init, double l_tar) {
  const double eb = l_init / n;
  Eigen::VectorXd a(n), lam = Eigen::VectorXd::Zero(2);
  for (int j = 0; j < n; ++j) a[j] = 0.9 * (0.5 * (n - 1) - j) / n * 2.0;  // upward arch guess
  PlanarElastica out;
  for (int it = 0; it < 100; ++it) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    double E = 0;
    for (int i = 1; i < n; ++i) {
      const double p = a[i] - a[i - 1], t = std::tan(p / 2), s2 = 1 + t * t;
      E += 2 * B2 * t * t / eb;
      const double d1 = 2 * B2 * t * s2 / eb;             // dE_i / dphi
      const double d2 = B2 * s2 * (s2 + 2 * t * t) / eb;  // d2E_i / dphi2
      g[i] += d1, g[i - 1] -= d1;
      H(i, i) += d2, H(i - 1, i - 1) += d2, H(i, i - 1) -= d2, H(i - 1, i) -= d2;
    }
    Eigen::VectorXd c(2);
    c << eb * a.array().cos().sum() - l_tar, eb * a.array().sin().sum();
    Eigen::MatrixXd A(2, n);
    A.row(0) = -eb * a.array().sin();
    A.row(1) = eb * a.array().cos();
    const Eigen::VectorXd r = g + A.transpose() * lam;
    out.residual = std::max(r.lpNorm<Eigen::Infinity>(), c.lpNorm<Eigen::Infinity>());
    out.energy = E;
    out.iterations = it;
    if (out.residual < 1e-13 * std::max(1.0, g.lpNorm<Eigen::Infinity>())) break;
    for (int j = 0; j < n; ++j) H(j, j) += -lam[0] * eb * std::cos(a[j]) - lam[1] * eb * std::sin(a[j]);
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + 2, n + 2);
    K.topLeftCorner(n, n) = H;
    K.topRightCorner(n, 2) = A.transpose();
    K.bottomLeftCorner(2, n) = A;
    Eigen::VectorXd rhs(n + 2);
    rhs << -r, -c;
    const Eigen::VectorXd step = K.fullPivLu().solve(rhs);
    a += step.head(n);
    lam += step.tail(2);
  }
  out.angles = a;
  return out;
}

// Bishop DOFs of a strand lying on the planar elastica (m1 = n0, theta = 0).
inline std::vector<double> planar_elastica_dofs(const StrandSpec& s, int num_dofs, const Eigen::VectorXd& angles) {
  const int n = s.edges;
  const double eb = s.length / n;
  const Vec3 c = (s.end - s.start).normalized();
  const Vec3 n0 = Vec3::UnitZ().cross(c).normalized();
  const Vec3 w = c.cross(n0);
  std::vector<double> q(num_dofs, 0.0);
  Vec3 x = s.start;
  for (int i = 0; i <= n; ++i) {
    for (int r = 0; r < 3; ++r) q[3 * i + r] = x[r];
    if (i < n) x += eb * (std::cos(angles[i]) * c + std::sin(angles[i]) * w);
  }
  return q;
}

}  // namespace iss::test
