#include "iss/free_energy.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "iss/support_stencil.hpp"

namespace iss {

double discrete_twist(const Vec3& t_prev, const Vec3& t_next, const Vec3& m1_prev, const Vec3& m1_next) {
  const Vec3 p = parallel_transport(m1_prev, t_prev, t_next);
  return signed_angle(p, m1_next, t_next);
}

RodEnergy geometry_energy(const StrandGeometry& g) {
  const int n = static_cast<int>(g.directors.size());
  if (static_cast<int>(g.vertices.size()) != n + 1)
    throw std::invalid_argument("geometry_energy: need one more vertex than directors");
  const double eb = g.rest_edge_length, lbar = 2.0 * eb;
  const auto& k = g.stiffness;
  std::vector<Vec3> e(n), t(n), m1(n), m2(n);
  for (int j = 0; j < n; ++j) {
    e[j] = g.vertices[j + 1] - g.vertices[j];
    t[j] = e[j].normalized();
    // Directors are stored to ~1e-16 of orthogonality; project so the frame is exactly adapted.
    m1[j] = (g.directors[j] - g.directors[j].dot(t[j]) * t[j]).normalized();
    m2[j] = t[j].cross(m1[j]);
  }
  RodEnergy E;
  for (int i = 1; i < n; ++i) {
    const Vec3 kb = 2.0 * e[i - 1].cross(e[i]) / (eb * eb + e[i - 1].dot(e[i]));
    for (int j = i - 1; j <= i; ++j) {
      const double w1 = kb.dot(m2[j]), w2 = -kb.dot(m1[j]);
      E.bending += (k.B1 * w1 * w1 + k.B2 * w2 * w2) / (2.0 * lbar);
    }
    const double tau = discrete_twist(t[i - 1], t[i], m1[i - 1], m1[i]);
    E.twisting += k.beta * tau * tau / lbar;
  }
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End}) {
    const int j = end == StrandEnd::Start ? 0 : n - 1;
    const RodEnergy Es = support_stencil_energy(g, end, e[j], t[j], m1[j], m2[j]);
    E.bending += Es.bending, E.twisting += Es.twisting;
  }
  return E;
}

RodEnergy support_stencil_energy(const StrandGeometry& g, StrandEnd end, const Vec3& e, const Vec3& t, const Vec3& m1,
                                 const Vec3& m2) {
  RodEnergy E;
  const auto& f = g.support(end);
  if (!f) return E;
  const auto w = refrod::support_strains(refrod::v3(e), refrod::v3(t), refrod::v3(m1), refrod::v3(m2), *f, end,
                                         g.rest_edge_length);
  refrod::support_energy(w, g.rest_edge_length, g.stiffness, E.bending, E.twisting);
  return E;
}

StrandGeometry strand_geometry(const BishopRod& rod, const RodState& s) {
  const auto& p = rod.parameters();
  return {s.x, s.m1, p.rest_edge_length, p.stiffness, p.start_support, p.end_support};
}

std::vector<double> bishop_dofs_from_geometry(const BishopRod& rod, const std::vector<Vec3>& vertices,
                                              const std::vector<Vec3>& directors) {
  const int n = rod.edges();
  if (static_cast<int>(vertices.size()) != n + 1 || static_cast<int>(directors.size()) != n)
    throw std::invalid_argument("bishop_dofs_from_geometry: vertex or director count does not match the rod");
  std::vector<double> q(rod.num_dofs(), 0.0);
  for (int i = 0; i <= n; ++i)
    for (int r = 0; r < 3; ++r) q[3 * i + r] = vertices[i][r];
  RodState s;
  evaluate_state(rod, q, s);  // Bishop frames depend on x only
  double prev = 0.0;
  for (int j = 0; j < n; ++j) {
    double th = std::atan2(directors[j].dot(s.v[j]), directors[j].dot(s.u[j]));
    if (j > 0) {  // unwrap: keep theta^j - theta^{j-1} in (-pi, pi]
      double d = std::remainder(th - prev, 2.0 * std::numbers::pi);
      th = prev + d;
    }
    q[rod.theta_dof(j)] = th;
    prev = th;
  }
  return q;
}

}  // namespace iss
