// The energy of the reference-frame strand, vertex stencil by vertex stencil: its value, gradient
// and banded Hessian in vertex unknowns and in edge-vector unknowns (reference_rod.hpp).
#include "iss/reference_rod.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>

#include "iss/jets.hpp"
#include "iss/support_stencil.hpp"
#include "reference_rod_internal.hpp"

namespace iss {

using refrod::V3;
using refrod::ad::Jet1;
using refrod::ad::Jet2;
using reference_rod_internal::check_edge_form;
using reference_rod_internal::edge_of;
using reference_rod_internal::vertex;

namespace {

// Vertex i's energy with AD over (e^{i-1}, e^i, theta^{i-1}, theta^i): 8 variables, in three
// layers, each in only the variables its quantities depend on:
//  * per edge, in its own 3 components: t, a, b (edge_reference) and the cross products below;
//  * in the 6 components of both edges, every quantity is a sum of dot products between an edge-0
//    and an edge-1 vector (split_dot), using exact identities of the orthonormal frames:
//      kb . a0 = 2 e1 . (a0 x e0) / D,  kb . b0 = 2 e1 . (b0 x e0) / D,
//      kb . a1 = 2 e0 . (e1 x a1) / D,  kb . b1 = 2 e0 . (e1 x b1) / D,  D = e-bar^2 + e0 . e1,
//    and, as P(t0 -> t1) u = u - (u . t1) / (1 + t0 . t1) (t0 + t1) for u perpendicular to t0,
//      m = atan2(y, x),  x = a0.a1 - k (t0.a1),  y = k (t0.b1) - a0.b1,  k = (a0.t1) / (1 + t0.t1);
//  * the angle terms (vertex_energy_from_invariants) in all 8.
// This is algebraically refrod::vertex_energy, which energy() evaluates in double; the
// finite-difference tests compare the two.
// The first layer: edge j's vector seeded in its own 3 variables and its frame. An edge's layer is
// the same for both stencils that share it.
template <template <int> class J>
struct EdgeLayer {
  V3<J<3>> x;
  refrod::EdgeReference<J<3>> f;
};
template <template <int> class J>
EdgeLayer<J> edge_layer(const ReferenceRod& rod, const Vec3& e, int j) {
  using refrod::ad::seed;
  EdgeLayer<J> out;
  out.x = {{seed<J, 3>(e[0], 0), seed<J, 3>(e[1], 1), seed<J, 3>(e[2], 2)}};
  out.f = refrod::edge_reference(out.x, rod.frames().tangent[j], rod.frames().director[j]);
  return out;
}

// The other two layers of vertex i from its edges' first layers.
template <template <int> class J>
void vertex_energy_jet(const ReferenceRod& rod, int i, const EdgeLayer<J>& E0, const EdgeLayer<J>& E1, double theta0,
                       double theta1, J<8>& bend, J<8>& tw) {
  using refrod::ad::lift;
  using refrod::ad::seed;
  using refrod::ad::split_dot;
  const VertexReference r = rod.vertex_reference(i);
  const auto& p = rod.parameters();
  constexpr std::array<int, 6> edges{0, 1, 2, 3, 4, 5};
  const auto &x0 = E0.x, &x1 = E1.x;
  const auto &f0 = E0.f, &f1 = E1.f;

  const J<6> kk = split_dot(f0.a, f1.t) / (1.0 + split_dot(f0.t, f1.t));
  const J<6> x = split_dot(f0.a, f1.a) - kk * split_dot(f0.t, f1.a);
  const J<6> y = kk * split_dot(f0.t, f1.b) - split_dot(f0.a, f1.b);
  using std::atan2;
  const J<6> raw = atan2(y, x);
  constexpr double two_pi = 2.0 * std::numbers::pi;
  const J<6> m = raw + two_pi * std::round((r.twist - raw.v) / two_pi);

  const J<6> s = 2.0 / (p.rest_edge_length * p.rest_edge_length + split_dot(x0, x1));
  const J<8> P0 = lift<8>(split_dot(cross(f0.a, x0), x1) * s, edges);
  const J<8> Q0 = lift<8>(split_dot(cross(f0.b, x0), x1) * s, edges);
  const J<8> P1 = lift<8>(split_dot(x0, cross(x1, f1.a)) * s, edges);
  const J<8> Q1 = lift<8>(split_dot(x0, cross(x1, f1.b)) * s, edges);
  const J<8> th0 = seed<J, 8>(theta0, 6), th1 = seed<J, 8>(theta1, 7);
  refrod::vertex_energy_from_invariants(P0, Q0, P1, Q1, lift<8>(m, edges), th0, th1, p.rest_edge_length,
                                        p.stiffness, bend, tw);
}

template <template <int> class J>
void vertex_energy_jet(const ReferenceRod& rod, std::span<const double> q, int i, J<8>& bend, J<8>& tw) {
  vertex_energy_jet(rod, i, edge_layer<J>(rod, vertex(q, i) - vertex(q, i - 1), i - 1),
                    edge_layer<J>(rod, vertex(q, i + 1) - vertex(q, i), i), q[rod.theta_dof(i - 1)],
                    q[rod.theta_dof(i)], bend, tw);
}

// ---- The fast path of the Hessian (energy_gradient_hessian, add_energy_hessian). ----
// The same first two layers as vertex_energy_jet, in the same operations, but
//  * the edge layer is evaluated once per edge and shared by the edge's two stencils;
//  * the angle layer is written out by hand instead of with 8-variable jets: with
//    w_1 = c Q - s P, w_2 = c P + s Q of an edge (c, s of its angle), d w_1 / d theta = -w_2 and
//    d w_2 / d theta = w_1, so its bending term (B1 w_1^2 + B2 w_2^2) / (2 l) has
//      d / d theta = (B2 - B1) w_1 w_2 / l,  d2 / d theta2 = (B2 - B1) (w_1^2 - w_2^2) / l,
//      d2 / d theta dx = (B2 - B1) (w_2 grad w_1 + w_1 grad w_2) / l,
//    and grad, Hessian in the 6 edge components follow from those of P, Q by the chain rule; the
//    twist term beta tau^2 / l with tau = theta^i - theta^{i-1} + m is quadratic in (m, angles).
// Checked against the layered-AD path (vertex_stencil) to rounding by the tests.

// Edge layer: e seeded in its own 3 variables, its length and frame (edge_reference's operations).
struct EdgeJets {
  Jet2<3> len;
  V3<Jet2<3>> t, a, b;
};

[[gnu::flatten]] void edge_jets(const Vec3& e, const Vec3& t_ref, const Vec3& a_ref, EdgeJets& out) {
  using refrod::ad::seed;
  const V3<Jet2<3>> x{{seed<Jet2, 3>(e[0], 0), seed<Jet2, 3>(e[1], 1), seed<Jet2, 3>(e[2], 2)}};
  out.len = sqrt(dot(x, x));
  out.t = x * (1.0 / out.len);
  out.a = refrod::transport(refrod::v3(a_ref), refrod::v3(t_ref), out.t);
  out.b = cross(out.t, out.a);
}

// Energy, gradient and the full symmetric Hessian of vertex i in (e^{i-1}, e^i, theta^{i-1}, theta^i).
struct Stencil8 {
  RodEnergy energy;
  Eigen::Matrix<double, 8, 1> g;
  Eigen::Matrix<double, 8, 8> H;
};

// With e = |e| t and the frames' identities a x t = -b, b x t = a, t x a = b, t x b = -a, the
// curvature invariants need only dot products of frame vectors:
//   kb . a0 = -S b0.t1,  kb . b0 = S a0.t1,  kb . a1 = S t0.b1,  kb . b1 = -S t0.a1,
//   S = 2 |e0| |e1| / (e-bar^2 + |e0| |e1| t0.t1),
// seven split dot products in all, shared with the reference twist.
[[gnu::flatten]] void vertex_stencil8(const EdgeJets& E0, const EdgeJets& E1, double th0, double th1, double branch,
                                      const RodParameters& p, Stencil8& out) {
  using refrod::ad::split_dot;
  using refrod::ad::split_mul;
  using J6 = Jet2<6>;
  const J6 a0t1 = split_dot(E0.a, E1.t), t0t1 = split_dot(E0.t, E1.t), t0a1 = split_dot(E0.t, E1.a);
  const J6 t0b1 = split_dot(E0.t, E1.b), a0a1 = split_dot(E0.a, E1.a), a0b1 = split_dot(E0.a, E1.b);
  const J6 b0t1 = split_dot(E0.b, E1.t);
  const J6 kk = a0t1 / (1.0 + t0t1);
  const J6 x = a0a1 - kk * t0a1;
  const J6 y = kk * t0b1 - a0b1;
  using std::atan2;
  const J6 raw = atan2(y, x);
  constexpr double two_pi = 2.0 * std::numbers::pi;
  const double m = raw.v + two_pi * std::round((branch - raw.v) / two_pi);  // derivatives: raw's
  const J6 ll = split_mul(E0.len, E1.len);
  const J6 S = (ll * 2.0) / (p.rest_edge_length * p.rest_edge_length + ll * t0t1);
  const J6 P0 = -(S * b0t1), Q0 = S * a0t1, P1 = S * t0b1, Q1 = -(S * t0a1);

  const auto& k = p.stiffness;
  const double lbar = 2.0 * p.rest_edge_length, cb = 1.0 / lbar, kt = k.beta / lbar;
  const double c0 = std::cos(th0), s0 = std::sin(th0), c1 = std::cos(th1), s1 = std::sin(th1);
  const double w01 = c0 * Q0.v - s0 * P0.v, w02 = c0 * P0.v + s0 * Q0.v;
  const double w11 = c1 * Q1.v - s1 * P1.v, w12 = c1 * P1.v + s1 * Q1.v;
  const double tau = th1 - th0 + m;
  out.energy.bending = (w01 * w01 * k.B1 + w02 * w02 * k.B2 + w11 * w11 * k.B1 + w12 * w12 * k.B2) * (1.0 / (2.0 * lbar));
  out.energy.twisting = tau * tau * kt;

  using V6 = Eigen::Matrix<double, 6, 1>;
  const V6 g01 = c0 * Q0.g - s0 * P0.g, g02 = c0 * P0.g + s0 * Q0.g;
  const V6 g11 = c1 * Q1.g - s1 * P1.g, g12 = c1 * P1.g + s1 * Q1.g;
  const V6& gm = raw.g;
  const double B1 = cb * k.B1, B2 = cb * k.B2, dB = cb * (k.B2 - k.B1), t2 = 2.0 * kt;
  out.g.head<6>() = (B1 * w01) * g01 + (B2 * w02) * g02 + (B1 * w11) * g11 + (B2 * w12) * g12 + (t2 * tau) * gm;
  out.g[6] = dB * w01 * w02 - t2 * tau;
  out.g[7] = dB * w11 * w12 + t2 * tau;

  // Second derivatives of w in the edge components enter only through sum_w (dE/dw) H_w, a
  // combination of the packed Hessians of P0, Q0, P1, Q1 and m.
  const double aw01 = B1 * w01, aw02 = B2 * w02, aw11 = B1 * w11, aw12 = B2 * w12;
  const J6::Packed hp = (aw01 * c0 + aw02 * s0) * Q0.h + (aw02 * c0 - aw01 * s0) * P0.h +
                        (aw11 * c1 + aw12 * s1) * Q1.h + (aw12 * c1 - aw11 * s1) * P1.h + (t2 * tau) * raw.h;
  auto& H = out.H;
  for (int j = 0, l = 0; j < 6; ++j)
    for (int i = j; i < 6; ++i, ++l)
      H(i, j) = hp[l] + B1 * (g01[i] * g01[j] + g11[i] * g11[j]) + B2 * (g02[i] * g02[j] + g12[i] * g12[j]) +
                t2 * gm[i] * gm[j];
  const V6 h6 = dB * (w02 * g01 + w01 * g02) - t2 * gm;
  const V6 h7 = dB * (w12 * g11 + w11 * g12) + t2 * gm;
  for (int i = 0; i < 6; ++i) H(6, i) = h6[i], H(7, i) = h7[i];
  H(6, 6) = dB * (w01 * w01 - w02 * w02) + t2;
  H(7, 7) = dB * (w11 * w11 - w12 * w12) + t2;
  H(7, 6) = -t2;
  for (int j = 0; j < 8; ++j)
    for (int i = j + 1; i < 8; ++i) H(j, i) = H(i, j);
}

// ---- The support stencils (support_stencil.hpp) of a strand clamped at its supports. ----
// Each is a function of its end edge's vector and angle only, differentiated in those 4 variables
// and handed on as a term of the interior stencil that shares the edge (vertex 1 for the start,
// n-1 for the end), so that every consumer of the vertex stencils takes it as it takes theirs.
using Vector8 = Eigen::Matrix<double, 8, 1>;
struct SupportJets {
  int stencil;                // the interior stencil it joins
  std::array<int, 4> locals;  // its (e, theta) among that stencil's 8 variables
  Jet2<4> bending, twisting;
};

// The interior stencil a support's stencil joins: vertex 1 for the start, n-1 for the end.
int support_stencil_vertex(const ReferenceRod& rod, StrandEnd end) {
  return end == StrandEnd::Start ? 1 : rod.edges() - 1;
}

// Calls visit(SupportJets) for each support of the rod; edge(j), theta(j) as for_each_stencil8's.
template <class Edge, class Theta, class F>
void for_each_support(const ReferenceRod& rod, Edge&& edge, Theta&& theta, F&& visit) {
  using refrod::ad::seed;
  const auto& p = rod.parameters();
  const int n = rod.edges();
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End}) {
    const auto& frame = p.support(end);
    if (!frame) continue;
    const bool start = end == StrandEnd::Start;
    const int j = start ? 0 : n - 1;
    const Vec3 e = edge(j);
    const V3<Jet2<4>> x{{seed<Jet2, 4>(e[0], 0), seed<Jet2, 4>(e[1], 1), seed<Jet2, 4>(e[2], 2)}};
    const auto f = refrod::edge_frame(x, seed<Jet2, 4>(theta(j), 3), rod.frames().tangent[j], rod.frames().director[j]);
    SupportJets s{support_stencil_vertex(rod, end),
                  start ? std::array<int, 4>{0, 1, 2, 6} : std::array<int, 4>{3, 4, 5, 7}, {}, {}};
    refrod::support_energy(refrod::support_strains(x, f.t, f.m1, f.m2, *frame, end, p.rest_edge_length),
                           p.rest_edge_length, p.stiffness, s.bending, s.twisting);
    visit(s);
  }
}

// Its gradient in the 8 variables of its stencil, and the gradient's term magnitudes.
void support_gradient8(const SupportJets& s, Vector8& g8, Vector8& a8) {
  g8.setZero(), a8.setZero();
  for (int a = 0; a < 4; ++a) {
    g8[s.locals[a]] = s.bending.g[a] + s.twisting.g[a];
    a8[s.locals[a]] = std::abs(s.bending.g[a]) + std::abs(s.twisting.g[a]);
  }
}

// Visits every interior vertex with its Stencil8, edge layers shared between neighbours, then each
// support stencil as a Stencil8 of the vertex it joins; edge(j) gives the vector of edge j, theta(j)
// its angle.
template <class Edge, class Theta, class F>
void for_each_stencil8(const ReferenceRod& rod, Edge&& edge, Theta&& theta, F&& visit) {
  const auto& f = rod.frames();
  const auto& p = rod.parameters();
  EdgeJets buf[2];
  edge_jets(edge(0), f.tangent[0], f.director[0], buf[0]);
  Stencil8 s;
  for (int i = 1; i < rod.edges(); ++i) {
    const EdgeJets& E0 = buf[(i - 1) & 1];
    EdgeJets& E1 = buf[i & 1];
    edge_jets(edge(i), f.tangent[i], f.director[i], E1);
    vertex_stencil8(E0, E1, theta(i - 1), theta(i), f.twist[i], p, s);
    visit(i, s);
  }
  for_each_support(rod, edge, theta, [&](const SupportJets& sj) {
    s.energy = {sj.bending.v, sj.twisting.v};
    Vector8 unused;
    support_gradient8(sj, s.g, unused);
    const auto H = (sj.bending + sj.twisting).hessian();
    s.H.setZero();
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) s.H(sj.locals[a], sj.locals[b]) = H(a, b);
    visit(sj.stencil, s);
  });
}

// Edge j's vector and angle in the vertex form q and in edge-vector unknowns qe (reference_rod.hpp,
// "Edge-vector unknowns"): what the stencil loops below read, whichever unknowns hold them.
auto vertex_form_edge(std::span<const double> q) {
  return [q](int j) { return Vec3(vertex(q, j + 1) - vertex(q, j)); };
}
auto vertex_form_theta(const ReferenceRod& rod, std::span<const double> q) {
  return [&rod, q](int j) { return q[rod.theta_dof(j)]; };
}
auto edge_form_edge(std::span<const double> qe) {
  return [qe](int j) { return edge_of(qe, j); };
}
auto edge_form_theta(const ReferenceRod& rod, std::span<const double> qe) {
  return [qe, n = rod.edges()](int j) { return qe[3 * n + j]; };
}

template <class F>
void for_each_stencil8(const ReferenceRod& rod, std::span<const double> q, F&& visit) {
  for_each_stencil8(rod, vertex_form_edge(q), vertex_form_theta(rod, q), visit);
}

template <class F>
void for_each_edge_form_stencil8(const ReferenceRod& rod, std::span<const double> qe, F&& visit) {
  for_each_stencil8(rod, edge_form_edge(qe), edge_form_theta(rod, qe), visit);
}

// The energy of every stencil (interior and supports) from its values alone.
template <class Edge, class Theta>
RodEnergy stencil_energy(const ReferenceRod& rod, Edge&& edge, Theta&& theta) {
  const auto& p = rod.parameters();
  RodEnergy E;
  for (int i = 1; i < rod.edges(); ++i) {
    double b = 0, t = 0;
    refrod::vertex_energy(refrod::v3(edge(i - 1)), refrod::v3(edge(i)), theta(i - 1), theta(i), rod.vertex_reference(i),
                          p.rest_edge_length, p.stiffness, b, t);
    E.bending += b;
    E.twisting += t;
  }
  for_each_support(rod, edge, theta, [&](const SupportJets& sj) { E.bending += sj.bending.v, E.twisting += sj.twisting.v; });
  return E;
}

// The energy and every stencil's gradient in its 8 local numbers (edges i-1, i and their angles),
// with the magnitudes of its terms; add(i, g8, a8) maps them onto the unknowns.
template <class Edge, class Theta, class Add>
RodEnergy stencil_energy_gradient(const ReferenceRod& rod, Edge&& edge, Theta&& theta, Add&& add) {
  RodEnergy E;
  EdgeLayer<Jet1> layer[2] = {edge_layer<Jet1>(rod, edge(0), 0), {}};
  for (int i = 1; i < rod.edges(); ++i) {
    layer[i & 1] = edge_layer<Jet1>(rod, edge(i), i);
    Jet1<8> b, t;
    vertex_energy_jet(rod, i, layer[(i - 1) & 1], layer[i & 1], theta(i - 1), theta(i), b, t);
    E.bending += b.v;
    E.twisting += t.v;
    add(i, b.g + t.g, b.g.cwiseAbs() + t.g.cwiseAbs());
  }
  for_each_support(rod, edge, theta, [&](const SupportJets& sj) {
    E.bending += sj.bending.v, E.twisting += sj.twisting.v;
    Vector8 g8, a8;
    support_gradient8(sj, g8, a8);
    add(sj.stencil, g8, a8);
  });
  return E;
}
}  // namespace

std::array<int, 11> ReferenceRod::stencil_dofs(int i) const {
  std::array<int, 11> d{};
  for (int r = 0; r < 9; ++r) d[r] = 3 * (i - 1) + r;
  d[9] = theta_dof(i - 1);
  d[10] = theta_dof(i);
  return d;
}

// ---------------------------------------------------------------------------------------------
RodEnergy energy(const ReferenceRod& rod, std::span<const double> q) {
  return stencil_energy(rod, vertex_form_edge(q), vertex_form_theta(rod, q));
}

RodEnergy energy_and_gradient(const ReferenceRod& rod, std::span<const double> q, std::span<double> grad,
                              std::span<double> magnitudes) {
  if (!magnitudes.empty() && magnitudes.size() != grad.size())
    throw std::invalid_argument("energy_and_gradient: magnitudes must match grad");
  std::fill(grad.begin(), grad.end(), 0.0);
  std::fill(magnitudes.begin(), magnitudes.end(), 0.0);
  // g = A^T g8 as map_to_stencil has it: A's entries are 0 and +-1, so no product rounds.
  const auto add = [&](int i, const Vector8& g8, const Vector8& a8) {
    const int v0 = 3 * (i - 1);
    for (int r = 0; r < 3; ++r) {
      grad[v0 + r] += -g8[r];
      grad[v0 + 3 + r] += g8[r] - g8[3 + r];
      grad[v0 + 6 + r] += g8[3 + r];
    }
    grad[rod.theta_dof(i - 1)] += g8[6];
    grad[rod.theta_dof(i)] += g8[7];
    if (!magnitudes.empty()) {
      for (int r = 0; r < 3; ++r) {
        magnitudes[v0 + r] += a8[r];
        magnitudes[v0 + 3 + r] += a8[r] + a8[3 + r];
        magnitudes[v0 + 6 + r] += a8[3 + r];
      }
      magnitudes[rod.theta_dof(i - 1)] += a8[6];
      magnitudes[rod.theta_dof(i)] += a8[7];
    }
  };
  return stencil_energy_gradient(rod, vertex_form_edge(q), vertex_form_theta(rod, q), add);
}

namespace {
// Through the constant map A = d(e^{i-1}, e^i, theta^{i-1}, theta^i) / d(stencil DOFs):
// g = A^T g8, H = A^T H8 A, written out (A has entries -1, +1 on the vertex blocks).
void map_to_stencil(const Eigen::Matrix<double, 8, 1>& g8, const Eigen::Matrix<double, 8, 8>& H8,
                    Eigen::Matrix<double, 11, 1>& g, Eigen::Matrix<double, 11, 11>& H) {
  for (int r = 0; r < 3; ++r) {
    g[r] = -g8[r];
    g[3 + r] = g8[r] - g8[3 + r];
    g[6 + r] = g8[3 + r];
  }
  g[9] = g8[6];
  g[10] = g8[7];
  Eigen::Matrix<double, 8, 11> HA;  // H8 A
  for (int r = 0; r < 8; ++r) {
    for (int c = 0; c < 3; ++c) {
      HA(r, c) = -H8(r, c);
      HA(r, 3 + c) = H8(r, c) - H8(r, 3 + c);
      HA(r, 6 + c) = H8(r, 3 + c);
    }
    HA(r, 9) = H8(r, 6);
    HA(r, 10) = H8(r, 7);
  }
  for (int c = 0; c < 11; ++c) {
    for (int r = 0; r < 3; ++r) {
      H(r, c) = -HA(r, c);
      H(3 + r, c) = HA(r, c) - HA(3 + r, c);
      H(6 + r, c) = HA(3 + r, c);
    }
    H(9, c) = HA(6, c);
    H(10, c) = HA(7, c);
  }
}
}  // namespace

StencilDerivatives vertex_stencil(const ReferenceRod& rod, std::span<const double> q, int i) {
  if (i < 1 || i >= rod.edges()) throw std::out_of_range("vertex_stencil: interior vertices only");
  Jet2<8> b, t;
  vertex_energy_jet(rod, q, i, b, t);
  StencilDerivatives s;
  s.energy.bending = b.v;
  s.energy.twisting = t.v;
  map_to_stencil(b.g + t.g, b.hessian() + t.hessian(), s.gradient, s.hessian);
  return s;
}

namespace {

// Every stencil's energy, gradient and Hessian in the order of stencil_dofs (map_to_stencil), handed
// to visit(i, g, H); returns the summed energies. Both assembling entry points below use it.
template <class Visit>
RodEnergy for_each_mapped_stencil(const ReferenceRod& rod, std::span<const double> q, Visit&& visit) {
  RodEnergy E;
  Eigen::Matrix<double, 11, 1> g;
  Eigen::Matrix<double, 11, 11> H;
  for_each_stencil8(rod, q, [&](int i, const Stencil8& s) {
    E.bending += s.energy.bending;
    E.twisting += s.energy.twisting;
    map_to_stencil(s.g, s.H, g, H);
    visit(i, g, H);
  });
  return E;
}

}  // namespace

RodEnergy energy_gradient_hessian(const ReferenceRod& rod, std::span<const double> q, std::span<double> grad,
                                  std::span<double> hess) {
  if (hess.size() != rod.hessian_structure().size())
    throw std::invalid_argument("energy_gradient_hessian: hess must match hessian_structure()");
  std::fill(grad.begin(), grad.end(), 0.0);
  std::fill(hess.begin(), hess.end(), 0.0);
  return for_each_mapped_stencil(rod, q, [&](int i, const auto& g, const auto& H) {
    const auto d = rod.stencil_dofs(i);
    const auto& idx = rod.stencil_structure_index(i);
    for (int a = 0; a < 11; ++a) {
      grad[d[a]] += g[a];
      for (int c = 0; c <= a; ++c) hess[idx[a * (a + 1) / 2 + c]] += H(a, c);
    }
  });
}

RodEnergy add_energy_hessian(const ReferenceRod& rod, std::span<const double> q, double scale,
                             std::span<const int> slot, std::span<double> out) {
  if (slot.size() != rod.hessian_structure().size())
    throw std::invalid_argument("add_energy_hessian: slot must match hessian_structure()");
  return for_each_mapped_stencil(rod, q, [&](int i, const auto&, const auto& H) {
    const auto& idx = rod.stencil_structure_index(i);
    for (int a = 0; a < 11; ++a)
      for (int c = 0; c <= a; ++c) {
        const int k = slot[idx[a * (a + 1) / 2 + c]];
        if (k >= 0) out[k] += scale * H(a, c);
      }
  });
}

RodEnergy energy_in_edges(const ReferenceRod& rod, std::span<const double> qe) {
  check_edge_form(rod, qe, "energy_in_edges");
  return stencil_energy(rod, edge_form_edge(qe), edge_form_theta(rod, qe));
}

RodEnergy energy_gradient_in_edges(const ReferenceRod& rod, std::span<const double> qe, std::span<double> grad,
                                   std::span<double> magnitudes) {
  check_edge_form(rod, qe, "energy_gradient_in_edges");
  if (grad.size() != qe.size() || (!magnitudes.empty() && magnitudes.size() != qe.size()))
    throw std::invalid_argument("energy_gradient_in_edges: grad and magnitudes must match q_e");
  std::fill(grad.begin(), grad.end(), 0.0);
  std::fill(magnitudes.begin(), magnitudes.end(), 0.0);
  const int n = rod.edges();
  const auto add = [&](int i, const Vector8& g8, const Vector8& a8) {
    for (int r = 0; r < 6; ++r) grad[3 * (i - 1) + r] += g8[r];
    grad[3 * n + i - 1] += g8[6];
    grad[3 * n + i] += g8[7];
    if (!magnitudes.empty()) {
      for (int r = 0; r < 6; ++r) magnitudes[3 * (i - 1) + r] += a8[r];
      magnitudes[3 * n + i - 1] += a8[6];
      magnitudes[3 * n + i] += a8[7];
    }
  };
  return stencil_energy_gradient(rod, edge_form_edge(qe), edge_form_theta(rod, qe), add);
}

RodEnergy for_each_edge_stencil(const ReferenceRod& rod, std::span<const double> qe,
                                const std::function<void(int, const EdgeStencil&)>& visit) {
  check_edge_form(rod, qe, "for_each_edge_stencil");
  RodEnergy E;
  EdgeStencil es;
  for_each_edge_form_stencil8(rod, qe, [&](int i, const Stencil8& s) {
    E.bending += s.energy.bending;
    E.twisting += s.energy.twisting;
    es.energy = s.energy;
    es.gradient = s.g;
    es.hessian = s.H;
    visit(i, es);
  });
  return E;
}

void for_each_edge_stencil_vertex(const ReferenceRod& rod, const std::function<void(int)>& visit) {
  for (int i = 1; i < rod.edges(); ++i) visit(i);  // for_each_stencil8's interior loop
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End})  // and for_each_support's
    if (rod.parameters().support(end)) visit(support_stencil_vertex(rod, end));
}
}  // namespace iss
