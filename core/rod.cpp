#include "iss/rod.hpp"

#include <cmath>
#include <stdexcept>

#include "iss/jets.hpp"
#include "iss/support_stencil.hpp"

namespace iss {

namespace {

int support_edge(const BishopRod& rod, StrandEnd end) { return end == StrandEnd::Start ? 0 : rod.edges() - 1; }

// The support stencils' energy (support_stencil.hpp) at state s, and with `grad` non-empty their
// gradient added into it: in (e, m1, m2) of the end edge by jets, then through the edge vector and
// the frame's motion (add_frame_functional_gradient).
RodEnergy add_support_energy(const BishopRod& rod, const RodState& s, std::span<double> grad) {
  using refrod::V3;
  using refrod::ad::Jet1;
  using refrod::ad::seed;
  const auto& p = rod.parameters();
  RodEnergy E;
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End}) {
    const auto& f = p.support(end);
    if (!f) continue;
    const int j = support_edge(rod, end);
    if (grad.empty()) {
      const auto w = refrod::support_strains(refrod::v3(s.e[j]), refrod::v3(s.t[j]), refrod::v3(s.m1[j]),
                                             refrod::v3(s.m2[j]), *f, end, p.rest_edge_length);
      double b = 0, t = 0;
      refrod::support_energy(w, p.rest_edge_length, p.stiffness, b, t);
      E.bending += b, E.twisting += t;
      continue;
    }
    using J = Jet1<9>;
    V3<J> e, m1, m2;
    for (int r = 0; r < 3; ++r) {
      e[r] = seed<Jet1, 9>(s.e[j][r], r);
      m1[r] = seed<Jet1, 9>(s.m1[j][r], 3 + r);
      m2[r] = seed<Jet1, 9>(s.m2[j][r], 6 + r);
    }
    const J len = sqrt(dot(e, e));
    const auto w = refrod::support_strains(e, e * (1.0 / len), m1, m2, *f, end, p.rest_edge_length);
    J b, t;
    refrod::support_energy(w, p.rest_edge_length, p.stiffness, b, t);
    E.bending += b.v, E.twisting += t.v;
    const Eigen::Matrix<double, 9, 1> g = b.g + t.g;
    for (int r = 0; r < 3; ++r) {
      grad[3 * (j + 1) + r] += g[r];
      grad[3 * j + r] -= g[r];
    }
    add_frame_functional_gradient(rod, s, j, g.segment<3>(3), g.segment<3>(6), Vec3::Zero(), 1.0, grad);
  }
  return E;
}

}  // namespace

BishopRod::BishopRod(const RodParameters& p) : StrandLayout(p.edges), p_(p) {
  if (p.edges < 2) throw std::invalid_argument("BishopRod: a strand needs at least 2 edges");
  if (!(p.rest_edge_length > 0)) throw std::invalid_argument("BishopRod: rest edge length must be positive");
}

Vec3 first_bishop_director(const Vec3& t_ref, const Vec3& d_ref, const Vec3& t0) {
  Vec3 u = parallel_transport(d_ref, t_ref, t0);
  u -= u.dot(t0) * t0;  // remove rounding drift so the frame stays orthonormal
  return u.normalized();
}

void evaluate_state(const BishopRod& rod, std::span<const double> q, RodState& s) {
  const int n = rod.edges();
  const auto& p = rod.parameters();
  const double eb = p.rest_edge_length;
  s.x.resize(n + 1);
  s.e.resize(n), s.t.resize(n), s.u.resize(n), s.v.resize(n), s.m1.resize(n), s.m2.resize(n);
  s.length.resize(n), s.theta.resize(n);
  s.kb.assign(n + 1, Vec3::Zero());
  s.kb_geo.assign(n + 1, Vec3::Zero());
  for (int i = 0; i <= n; ++i) s.x[i] = Vec3(q[3 * i], q[3 * i + 1], q[3 * i + 2]);
  for (int j = 0; j < n; ++j) {
    s.e[j] = s.x[j + 1] - s.x[j];
    s.length[j] = s.e[j].norm();
    s.t[j] = s.e[j] / s.length[j];
    s.theta[j] = q[rod.theta_dof(j)];
  }
  s.kb_reference = geometric_curvature_binormal(p.reference_tangent, s.t[0]);
  s.u[0] = first_bishop_director(p.reference_tangent, p.reference_director, s.t[0]);
  for (int j = 1; j < n; ++j) {
    Vec3 u = parallel_transport(s.u[j - 1], s.t[j - 1], s.t[j]);
    u -= u.dot(s.t[j]) * s.t[j];
    s.u[j] = u.normalized();
  }
  for (int j = 0; j < n; ++j) {
    s.v[j] = s.t[j].cross(s.u[j]);
    const double c = std::cos(s.theta[j]), sn = std::sin(s.theta[j]);
    s.m1[j] = c * s.u[j] + sn * s.v[j];
    s.m2[j] = -sn * s.u[j] + c * s.v[j];
  }
  for (int i = 1; i < n; ++i) {
    const Vec3& a = s.e[i - 1];
    const Vec3& c = s.e[i];
    s.kb[i] = 2.0 * a.cross(c) / (eb * eb + a.dot(c));
    s.kb_geo[i] = geometric_curvature_binormal(a, c);
  }
}

RodEnergy energy(const BishopRod& rod, const RodState& s) {
  const int n = rod.edges();
  const auto& k = rod.parameters().stiffness;
  const double lbar = rod.voronoi_length();
  RodEnergy E;
  for (int i = 1; i < n; ++i) {
    for (int j = i - 1; j <= i; ++j) {
      const double w1 = s.kb[i].dot(s.m2[j]), w2 = -s.kb[i].dot(s.m1[j]);
      E.bending += (k.B1 * w1 * w1 + k.B2 * w2 * w2) / (2.0 * lbar);
    }
    const double tau = s.theta[i] - s.theta[i - 1];
    E.twisting += k.beta * tau * tau / lbar;
  }
  const RodEnergy Es = add_support_energy(rod, s, {});
  E.bending += Es.bending, E.twisting += Es.twisting;
  return E;
}

// Derivation (checked by the finite-difference tests, tests/test_rod_derivatives.cpp):
//  * omega_i^j = (kb_i . m2^j, -kb_i . m1^j). kb_i is perpendicular to both tangents at vertex i, so
//    when x moves, only kb_i itself and the rotation of the frame about t^j (angle alpha^j) change
//    omega: d omega = (dkb . m2, -dkb . m1) + (dalpha^j + dtheta^j) (omega_2, -omega_1).
//  * Hence dE/dx = (terms through kb) + sum_j G_j d alpha^j/dx, where G_j = dE_bend/dtheta^j. Only the
//    bending part enters: E_twist = sum beta (theta^i - theta^{i-1})^2 / l-bar does not depend on x in
//    this parametrisation. The paper's Eq. 5 multiplies the holonomy by the derivative of the whole
//    energy and its Eq. 6 adds the same frame rotation a second time inside grad omega; either way the
//    twist would be counted where it does not act, and the frame rotation twice.
//  * alpha^j = alpha^0 + sum_{k=1..j} psi_k (holonomy). With kb the geometric binormal at vertex k,
//    d psi_k / d x_{k-1} = kb / (2 |e^{k-1}|), d psi_k / d x_{k+1} = -kb / (2 |e^k|), and
//    d psi_k / d x_k = -(both): the paper's Eq. 8, with the current edge lengths (exact off the
//    constraint manifold too). alpha^0 follows t^0 from the reference tangent like a virtual vertex.
//  * sum_j G_j d alpha^j = S_0 d alpha^0 + sum_k S_k d psi_k with suffix sums S_k = sum_{j>=k} G_j: O(n).
//  * Paper Eq. 4 is right once B^j omega is read with the signs above: dE_bend/dtheta^j =
//    sum_i (B1 - B2) omega_1 omega_2 / l-bar_i.
RodEnergy energy_and_gradient(const BishopRod& rod, const RodState& s, std::span<double> grad) {
  const int n = rod.edges();
  const auto& prm = rod.parameters();
  const auto& k = prm.stiffness;
  const double lbar = rod.voronoi_length();
  const double eb2 = prm.rest_edge_length * prm.rest_edge_length;
  std::fill(grad.begin(), grad.end(), 0.0);
  auto gx = [&](int i) { return Eigen::Map<Vec3>(grad.data() + 3 * i); };
  std::vector<double> G(n, 0.0);
  RodEnergy E;
  for (int i = 1; i < n; ++i) {
    const Vec3& kb = s.kb[i];
    Vec3 g = Vec3::Zero();  // dE_i / d kb_i
    for (int j = i - 1; j <= i; ++j) {
      const double w1 = kb.dot(s.m2[j]), w2 = -kb.dot(s.m1[j]);
      E.bending += (k.B1 * w1 * w1 + k.B2 * w2 * w2) / (2.0 * lbar);
      g += (k.B1 * w1 * s.m2[j] - k.B2 * w2 * s.m1[j]) / lbar;
      G[j] += (k.B1 - k.B2) * w1 * w2 / lbar;
    }
    const Vec3& a = s.e[i - 1];
    const Vec3& c = s.e[i];
    const double d = eb2 + a.dot(c);
    const double kg = kb.dot(g);
    const Vec3 dEa = (2.0 * c.cross(g) - kg * c) / d;  // d E_i / d e^{i-1}
    const Vec3 dEc = (2.0 * g.cross(a) - kg * a) / d;  // d E_i / d e^i
    gx(i - 1) -= dEa;
    gx(i) += dEa - dEc;
    gx(i + 1) += dEc;

    const double tau = s.theta[i] - s.theta[i - 1];
    E.twisting += k.beta * tau * tau / lbar;
    grad[rod.theta_dof(i)] += 2.0 * k.beta * tau / lbar;
    grad[rod.theta_dof(i - 1)] -= 2.0 * k.beta * tau / lbar;
  }
  for (int j = 0; j < n; ++j) grad[rod.theta_dof(j)] += G[j];

  double S = 0.0;  // suffix sum of G
  for (int kk = n - 1; kk >= 1; --kk) {
    S += G[kk];
    const Vec3 dprev = s.kb_geo[kk] / (2.0 * s.length[kk - 1]);
    const Vec3 dnext = -s.kb_geo[kk] / (2.0 * s.length[kk]);
    gx(kk - 1) += S * dprev;
    gx(kk) -= S * (dprev + dnext);
    gx(kk + 1) += S * dnext;
  }
  S += G[0];
  const Vec3 d1 = -s.kb_reference / (2.0 * s.length[0]);
  gx(0) -= S * d1;
  gx(1) += S * d1;
  const RodEnergy Es = add_support_energy(rod, s, grad);
  E.bending += Es.bending, E.twisting += Es.twisting;
  return E;
}

void bishop_twist_gradient(const RodState& s, int j, std::vector<Vec3>& dalpha) {
  dalpha.assign(j + 2, Vec3::Zero());
  const Vec3 d1 = -s.kb_reference / (2.0 * s.length[0]);
  dalpha[0] -= d1;
  dalpha[1] += d1;
  for (int kk = 1; kk <= j; ++kk) {
    const Vec3 dprev = s.kb_geo[kk] / (2.0 * s.length[kk - 1]);
    const Vec3 dnext = -s.kb_geo[kk] / (2.0 * s.length[kk]);
    dalpha[kk - 1] += dprev;
    dalpha[kk] -= dprev + dnext;
    dalpha[kk + 1] += dnext;
  }
}

void add_frame_functional_gradient(const BishopRod& rod, const RodState& s, int j, const Vec3& a,
                                   const Vec3& b, const Vec3& c, double scale, std::span<double> grad) {
  const Vec3& t = s.t[j];
  const Vec3& m1 = s.m1[j];
  const Vec3& m2 = s.m2[j];
  // Tangent part: dt = (I - t t^T)(dx_{j+1} - dx_j) / |e^j|.
  Vec3 w = -a.dot(t) * m1 - b.dot(t) * m2 + (c - c.dot(t) * t);
  w /= s.length[j];
  for (int r = 0; r < 3; ++r) {
    grad[3 * (j + 1) + r] += scale * w[r];
    grad[3 * j + r] -= scale * w[r];
  }
  // Rotation about t: theta^j directly, and the holonomy through every earlier vertex.
  const double rot = a.dot(m2) - b.dot(m1);
  grad[rod.theta_dof(j)] += scale * rot;
  std::vector<Vec3> dalpha;
  bishop_twist_gradient(s, j, dalpha);
  for (int i = 0; i <= j + 1; ++i)
    for (int r = 0; r < 3; ++r) grad[3 * i + r] += scale * rot * dalpha[i][r];
}

}  // namespace iss
