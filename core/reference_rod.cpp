#include "iss/reference_rod.hpp"

#include "iss/jets.hpp"
#include "iss/overlap_kernels.hpp"

#include <functional>

#include <algorithm>
#include <string>
#include <type_traits>
#include <stdexcept>

namespace iss {



using refrod::V3;
using refrod::ad::Jet1;
using refrod::ad::Jet2;

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

Vec3 vertex(std::span<const double> q, int i) { return Vec3(q[3 * i], q[3 * i + 1], q[3 * i + 2]); }

void check_frames(const RodParameters& p, const ReferenceFrames& f) {
  const size_t n = static_cast<size_t>(p.edges);
  if (f.tangent.size() != n || f.director.size() != n || f.twist.size() != n + 1)
    throw std::invalid_argument("ReferenceRod: frames need one tangent and director per edge, n + 1 twists");
  // The derivative layers use identities of orthonormal frames (reference_rod.hpp); frames made by
  // make_reference_frames or reference_frames_at satisfy them to rounding.
  for (size_t j = 0; j < n; ++j) {
    const Vec3 &t = f.tangent[j], &a = f.director[j];
    if (std::abs(t.norm() - 1.0) > 1e-12 || std::abs(a.norm() - 1.0) > 1e-12 || std::abs(t.dot(a)) > 1e-12)
      throw std::invalid_argument("ReferenceRod: reference frames must be orthonormal (use make_reference_frames)");
  }
}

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

// Visits every interior vertex with its Stencil8, edge layers shared between neighbours; edge(j)
// gives the vector of edge j, theta(j) its angle.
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
}

template <class F>
void for_each_stencil8(const ReferenceRod& rod, std::span<const double> q, F&& visit) {
  for_each_stencil8(
      rod, [&](int j) { return Vec3(vertex(q, j + 1) - vertex(q, j)); }, [&](int j) { return q[rod.theta_dof(j)]; },
      visit);
}

// The same in edge-vector unknowns (reference_rod.hpp, "Edge-vector unknowns").
template <class F>
void for_each_edge_form_stencil8(const ReferenceRod& rod, std::span<const double> qe, F&& visit) {
  const int n = rod.edges();
  for_each_stencil8(
      rod, [&](int j) { return Vec3(qe[3 * j], qe[3 * j + 1], qe[3 * j + 2]); }, [&](int j) { return qe[3 * n + j]; },
      visit);
}

// Wraps v onto the branch within pi of `near`.
double unwrap(double v, double near) { return near + std::remainder(v - near, kTwoPi); }

}  // namespace

// ---------------------------------------------------------------------------------------------
ReferenceFrames make_reference_frames(const std::vector<Vec3>& tangents, const std::vector<Vec3>& directors) {
  if (tangents.size() != directors.size() || tangents.size() < 2)
    throw std::invalid_argument("make_reference_frames: need as many directors as tangents, at least 2");
  const int n = static_cast<int>(tangents.size());
  ReferenceFrames f;
  f.tangent.resize(n), f.director.resize(n);
  f.twist.assign(n + 1, 0.0);
  for (int j = 0; j < n; ++j) {
    f.tangent[j] = tangents[j].normalized();
    f.director[j] = (directors[j] - directors[j].dot(f.tangent[j]) * f.tangent[j]).normalized();
  }
  for (int i = 1; i < n; ++i) {
    const Vec3 p = parallel_transport(f.director[i - 1], f.tangent[i - 1], f.tangent[i]);
    f.twist[i] = signed_angle(p, f.director[i], f.tangent[i]);
  }
  return f;
}

ReferenceFrames reference_frames_from_bishop(const RodState& s) { return make_reference_frames(s.t, s.u); }

ReferenceRod::ReferenceRod(const RodParameters& p, ReferenceFrames frames)
    : StrandLayout(p.edges), p_(p), f_(std::move(frames)) {
  if (p.edges < 2) throw std::invalid_argument("ReferenceRod: a strand needs at least 2 edges");
  if (!(p.rest_edge_length > 0)) throw std::invalid_argument("ReferenceRod: rest edge length must be positive");
  check_frames(p_, f_);
  const int n = p.edges;
  // Union of the stencils' lower triangles, sorted by (row, col), written down row by row instead
  // of sorting the stencils' 66 (n - 1) entries (a stage builds one rod per strand per subproblem).
  // A stencil i holds x_{i-1}, x_i, x_{i+1}, theta^{i-1}, theta^i (1 <= i <= n - 1), so the columns
  // c <= r of row r are:
  //  * vertex v's rows: the vertex columns from x_{max(v-2, 0)} on, contiguous up to r;
  //  * theta^j's rows (stencils max(j, 1) .. min(j + 1, n - 1)): the contiguous vertex columns of
  //    those stencils, then theta^{j-1} (if j >= 1) and theta^j.
  // The tests compare this with the sorted union.
  const int nd = num_dofs(), nvd = 3 * (n + 1);
  std::vector<int> row_start(nd + 1), first_col(nd), vertex_cols(nd), first_theta(nd);
  for (int r = 0; r < nd; ++r) {
    if (r < nvd) {
      first_col[r] = 3 * std::max(r / 3 - 2, 0);
      vertex_cols[r] = r - first_col[r] + 1;
      first_theta[r] = nd;
      row_start[r + 1] = row_start[r] + vertex_cols[r];
    } else {
      const int j = r - nvd, lo = std::max(j, 1), hi = std::min(j + 1, n - 1);
      first_col[r] = 3 * (lo - 1);
      vertex_cols[r] = 3 * (hi + 2) - first_col[r];
      first_theta[r] = theta_dof(std::max(j - 1, 0));
      row_start[r + 1] = row_start[r] + vertex_cols[r] + (r - first_theta[r] + 1);
    }
  }
  structure_.resize(row_start[nd]);
  for (int r = 0; r < nd; ++r) {
    int k = row_start[r];
    for (int c = first_col[r]; c < first_col[r] + vertex_cols[r]; ++c) structure_[k++] = {r, c};
    for (int c = first_theta[r]; c <= r; ++c) structure_[k++] = {r, c};
  }
  auto position = [&](int r, int c) {
    return c < nvd ? row_start[r] + (c - first_col[r]) : row_start[r] + vertex_cols[r] + (c - first_theta[r]);
  };
  stencil_index_.assign(n, {});
  for (int i = 1; i < n; ++i) {
    const auto d = stencil_dofs(i);
    for (int a = 0; a < 11; ++a)
      for (int b = 0; b <= a; ++b) stencil_index_[i][a * (a + 1) / 2 + b] = position(d[a], d[b]);
  }
}

void ReferenceRod::set_frames(ReferenceFrames f) {
  check_frames(p_, f);
  f_ = std::move(f);
}

std::array<int, 11> ReferenceRod::stencil_dofs(int i) const {
  std::array<int, 11> d{};
  for (int r = 0; r < 9; ++r) d[r] = 3 * (i - 1) + r;
  d[9] = theta_dof(i - 1);
  d[10] = theta_dof(i);
  return d;
}

// ---------------------------------------------------------------------------------------------
RodEnergy energy(const ReferenceRod& rod, std::span<const double> q) {
  const auto& p = rod.parameters();
  RodEnergy E;
  for (int i = 1; i < rod.edges(); ++i) {
    const Vec3 e0 = vertex(q, i) - vertex(q, i - 1), e1 = vertex(q, i + 1) - vertex(q, i);
    double b = 0, t = 0;
    refrod::vertex_energy(refrod::v3(e0), refrod::v3(e1), q[rod.theta_dof(i - 1)], q[rod.theta_dof(i)],
                          rod.vertex_reference(i), p.rest_edge_length, p.stiffness, b, t);
    E.bending += b;
    E.twisting += t;
  }
  return E;
}

RodEnergy energy_and_gradient(const ReferenceRod& rod, std::span<const double> q, std::span<double> grad,
                              std::span<double> magnitudes) {
  if (!magnitudes.empty() && magnitudes.size() != grad.size())
    throw std::invalid_argument("energy_and_gradient: magnitudes must match grad");
  std::fill(grad.begin(), grad.end(), 0.0);
  std::fill(magnitudes.begin(), magnitudes.end(), 0.0);
  RodEnergy E;
  EdgeLayer<Jet1> layer[2] = {edge_layer<Jet1>(rod, vertex(q, 1) - vertex(q, 0), 0), {}};
  for (int i = 1; i < rod.edges(); ++i) {
    layer[i & 1] = edge_layer<Jet1>(rod, vertex(q, i + 1) - vertex(q, i), i);
    Jet1<8> b, t;
    vertex_energy_jet(rod, i, layer[(i - 1) & 1], layer[i & 1], q[rod.theta_dof(i - 1)], q[rod.theta_dof(i)], b, t);
    E.bending += b.v;
    E.twisting += t.v;
    // g = A^T g8 as map_to_stencil has it: A's entries are 0 and +-1, so no product rounds.
    const Eigen::Matrix<double, 8, 1> g8 = b.g + t.g;
    const int v0 = 3 * (i - 1);
    for (int r = 0; r < 3; ++r) {
      grad[v0 + r] += -g8[r];
      grad[v0 + 3 + r] += g8[r] - g8[3 + r];
      grad[v0 + 6 + r] += g8[3 + r];
    }
    grad[rod.theta_dof(i - 1)] += g8[6];
    grad[rod.theta_dof(i)] += g8[7];
    if (!magnitudes.empty()) {
      const Eigen::Matrix<double, 8, 1> a8 = b.g.cwiseAbs() + t.g.cwiseAbs();
      for (int r = 0; r < 3; ++r) {
        magnitudes[v0 + r] += a8[r];
        magnitudes[v0 + 3 + r] += a8[r] + a8[3 + r];
        magnitudes[v0 + 6 + r] += a8[3 + r];
      }
      magnitudes[rod.theta_dof(i - 1)] += a8[6];
      magnitudes[rod.theta_dof(i)] += a8[7];
    }
  }
  return E;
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

// ---------------------------------------------------------------------------------------------
namespace {
void check_edge_form(const ReferenceRod& rod, std::span<const double> qe, const char* who) {
  if (static_cast<int>(qe.size()) != edge_form_size(rod))
    throw std::invalid_argument(std::string(who) + ": q_e must have 4 n entries (edges, then angles)");
}
Vec3 edge_of(std::span<const double> qe, int j) { return Vec3(qe[3 * j], qe[3 * j + 1], qe[3 * j + 2]); }
}  // namespace

RodEnergy energy_in_edges(const ReferenceRod& rod, std::span<const double> qe) {
  check_edge_form(rod, qe, "energy_in_edges");
  const auto& p = rod.parameters();
  const int n = rod.edges();
  RodEnergy E;
  for (int i = 1; i < n; ++i) {
    double b = 0, t = 0;
    refrod::vertex_energy(refrod::v3(edge_of(qe, i - 1)), refrod::v3(edge_of(qe, i)), qe[3 * n + i - 1], qe[3 * n + i],
                          rod.vertex_reference(i), p.rest_edge_length, p.stiffness, b, t);
    E.bending += b;
    E.twisting += t;
  }
  return E;
}

RodEnergy energy_gradient_in_edges(const ReferenceRod& rod, std::span<const double> qe, std::span<double> grad,
                                   std::span<double> magnitudes) {
  check_edge_form(rod, qe, "energy_gradient_in_edges");
  if (grad.size() != qe.size() || (!magnitudes.empty() && magnitudes.size() != qe.size()))
    throw std::invalid_argument("energy_gradient_in_edges: grad and magnitudes must match q_e");
  std::fill(grad.begin(), grad.end(), 0.0);
  std::fill(magnitudes.begin(), magnitudes.end(), 0.0);
  const int n = rod.edges();
  RodEnergy E;
  EdgeLayer<Jet1> layer[2] = {edge_layer<Jet1>(rod, edge_of(qe, 0), 0), {}};
  for (int i = 1; i < n; ++i) {
    layer[i & 1] = edge_layer<Jet1>(rod, edge_of(qe, i), i);
    Jet1<8> b, t;
    vertex_energy_jet(rod, i, layer[(i - 1) & 1], layer[i & 1], qe[3 * n + i - 1], qe[3 * n + i], b, t);
    E.bending += b.v;
    E.twisting += t.v;
    const Eigen::Matrix<double, 8, 1> g8 = b.g + t.g;
    for (int r = 0; r < 6; ++r) grad[3 * (i - 1) + r] += g8[r];
    grad[3 * n + i - 1] += g8[6];
    grad[3 * n + i] += g8[7];
    if (!magnitudes.empty()) {
      for (int r = 0; r < 6; ++r) magnitudes[3 * (i - 1) + r] += std::abs(b.g[r]) + std::abs(t.g[r]);
      magnitudes[3 * n + i - 1] += std::abs(b.g[6]) + std::abs(t.g[6]);
      magnitudes[3 * n + i] += std::abs(b.g[7]) + std::abs(t.g[7]);
    }
  }
  return E;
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

std::vector<double> edge_form(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  std::vector<double> qe(static_cast<size_t>(edge_form_size(rod)));
  for (int j = 0; j < n; ++j) {
    const Vec3 e = vertex(q, j + 1) - vertex(q, j);
    for (int r = 0; r < 3; ++r) qe[3 * j + r] = e[r];
    qe[3 * n + j] = q[rod.theta_dof(j)];
  }
  return qe;
}

std::vector<double> vertex_form(const ReferenceRod& rod, std::span<const double> qe, const Vec3& base) {
  check_edge_form(rod, qe, "vertex_form");
  const int n = rod.edges();
  std::vector<double> q(static_cast<size_t>(rod.num_dofs()));
  Vec3 x = base;
  for (int i = 0; i <= n; ++i) {
    for (int r = 0; r < 3; ++r) q[3 * i + r] = x[r];
    if (i < n) x += edge_of(qe, i);
  }
  for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = qe[3 * n + j];
  return q;
}

double reference_twist(const ReferenceRod& rod, std::span<const double> q, int i) {
  if (i < 1 || i >= rod.edges()) throw std::out_of_range("reference_twist: interior vertices only");
  const auto r = rod.vertex_reference(i);
  const Vec3 e0 = vertex(q, i) - vertex(q, i - 1), e1 = vertex(q, i + 1) - vertex(q, i);
  const auto f0 = refrod::edge_reference(refrod::v3(e0), r.t0, r.a0);
  const auto f1 = refrod::edge_reference(refrod::v3(e1), r.t1, r.a1);
  return refrod::reference_twist(f0.t, f0.a, f1.t, f1.a, r.twist);
}

double twist(const ReferenceRod& rod, std::span<const double> q, int i) {
  return q[rod.theta_dof(i)] - q[rod.theta_dof(i - 1)] + reference_twist(rod, q, i);
}

// ---------------------------------------------------------------------------------------------
namespace {
Vec3 to_vec(const V3<double>& v) { return Vec3(v[0], v[1], v[2]); }

refrod::EdgeFrame<double> frame_at(const ReferenceRod& rod, std::span<const double> q, int j) {
  const Vec3 e = vertex(q, j + 1) - vertex(q, j);
  return refrod::edge_frame(refrod::v3(e), q[rod.theta_dof(j)], rod.frames().tangent[j], rod.frames().director[j]);
}
}  // namespace

StrandGeometry strand_geometry(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  StrandGeometry g;
  g.vertices.resize(n + 1);
  g.directors.resize(n);
  for (int i = 0; i <= n; ++i) g.vertices[i] = vertex(q, i);
  for (int j = 0; j < n; ++j) g.directors[j] = to_vec(frame_at(rod, q, j).m1);
  g.rest_edge_length = rod.parameters().rest_edge_length;
  g.stiffness = rod.parameters().stiffness;
  return g;
}

std::vector<double> dofs_from_geometry(const ReferenceRod& rod, const std::vector<Vec3>& vertices,
                                       const std::vector<Vec3>& directors, double theta0_hint) {
  const int n = rod.edges();
  if (static_cast<int>(vertices.size()) != n + 1 || static_cast<int>(directors.size()) != n)
    throw std::invalid_argument("dofs_from_geometry: vertex or director count does not match the rod");
  std::vector<double> q(rod.num_dofs(), 0.0);
  for (int i = 0; i <= n; ++i)
    for (int r = 0; r < 3; ++r) q[3 * i + r] = vertices[i][r];
  // With theta = 0 the frame's m1 is a^j and m2 is b^j = t^j x a^j.
  for (int j = 0; j < n; ++j) {
    const auto f = frame_at(rod, q, j);
    const double raw = std::atan2(directors[j].dot(to_vec(f.m2)), directors[j].dot(to_vec(f.m1)));
    // tau_j = theta^j - theta^{j-1} + m_j lands in [-pi, pi]; m_j does not depend on theta.
    q[rod.theta_dof(j)] = j == 0 ? unwrap(raw, theta0_hint)
                                 : unwrap(raw, q[rod.theta_dof(j - 1)] - reference_twist(rod, q, j));
  }
  return q;
}

ReferenceFrames reference_frames_at(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  ReferenceFrames f;
  f.tangent.resize(n), f.director.resize(n);
  f.twist.assign(n + 1, 0.0);
  for (int j = 0; j < n; ++j) {
    const auto fr = frame_at(rod, q, j);
    const Vec3 t = to_vec(fr.t);
    f.tangent[j] = t;
    f.director[j] = (to_vec(fr.a) - to_vec(fr.a).dot(t) * t).normalized();
  }
  for (int i = 1; i < n; ++i) f.twist[i] = reference_twist(rod, q, i);
  return f;
}

// ---------------------------------------------------------------------------------------------
namespace {

// Evaluates f on N seeded jets J<N> and packs what they carry. f takes std::array<J<N>, N> (any J)
// and returns std::array<J<N>, R>.
template <template <int> class J, int R, int N, class F>
void evaluate_local(const std::array<double, N>& values, F& f, LocalConstraint<R, N>& out) {
  std::array<J<N>, N> v;
  for (int k = 0; k < N; ++k) v[k] = refrod::ad::seed<J, N>(values[k], k);
  const std::array<J<N>, R> c = f(v);
  for (int r = 0; r < R; ++r) {
    out.value[r] = c[r].v;
    if constexpr (requires { c[r].g; }) out.gradient.row(r) = c[r].g.transpose();
    if constexpr (requires { c[r].h; }) out.hessian[r] = c[r].hessian();
  }
}

// The jets of the lowest order that gives what `order` asks for.
template <int R, int N, class F>
LocalConstraint<R, N> local_constraint(const std::array<LocalDof, N>& dofs, const std::array<double, N>& values,
                                       ConstraintOrder order, F&& f) {
  LocalConstraint<R, N> out;
  out.dofs = dofs;
  switch (order) {
    case ConstraintOrder::Value: evaluate_local<refrod::ad::Jet0, R, N>(values, f, out); break;
    case ConstraintOrder::Gradient: evaluate_local<Jet1, R, N>(values, f, out); break;
    case ConstraintOrder::Hessian: evaluate_local<Jet2, R, N>(values, f, out); break;
  }
  return out;
}

template <class T>
V3<T> vec_of(const std::array<T, 10>& v, int first) {
  return {{v[first], v[first + 1], v[first + 2]}};
}

void check_edge(const ReferenceRod& rod, int j, const char* who) {
  if (j < 0 || j >= rod.edges()) throw std::out_of_range(std::string(who) + ": edge out of range");
}

// Top x_e, x_{e+1}, theta^e, bottom x_l.
std::array<LocalDof, 10> overlap_dofs(const ReferenceRod& top, int e, int l, std::array<double, 10>& values,
                                      std::span<const double> q_top, std::span<const double> q_bottom) {
  std::array<LocalDof, 10> d{};
  for (int r = 0; r < 6; ++r) d[r] = {0, 3 * e + r}, values[r] = q_top[3 * e + r];
  d[6] = {0, top.theta_dof(e)};
  values[6] = q_top[top.theta_dof(e)];
  for (int r = 0; r < 3; ++r) d[7 + r] = {1, 3 * l + r}, values[7 + r] = q_bottom[3 * l + r];
  return d;
}

// m2^e and D = x_p - x_l on the overlap's 10 variables.
template <class T>
void overlap_geometry(const ReferenceRod& top, int p, int e, const std::array<T, 10>& v, V3<T>& D, V3<T>& m2) {
  const V3<T> x0 = vec_of(v, 0), x1 = vec_of(v, 3), xl = vec_of(v, 7);
  const auto f = refrod::edge_frame(x1 - x0, v[6], top.frames().tangent[e], top.frames().director[e]);
  m2 = f.m2;
  D = (p == e ? x0 : x1) - xl;
}

}  // namespace

LocalConstraint<1, 6> edge_length(const ReferenceRod& rod, std::span<const double> q, int j, double rest_length,
                                  ConstraintOrder order) {
  check_edge(rod, j, "edge_length");
  std::array<LocalDof, 6> d{};
  std::array<double, 6> x{};
  for (int r = 0; r < 6; ++r) d[r] = {0, 3 * j + r}, x[r] = q[3 * j + r];
  // sqrt(e . e) with e = x_{j+1} - x_j, written out in the operations (and so the rounding) of the
  // 6-variable jets: with G = d(e . e) = 2 (-e, e), the gradient is G / (2 |e|) and the Hessian
  // d1 d2(e . e) + d2 G G^T, d1 = 1 / (2 |e|), d2 = -1 / (4 |e|^3), d2(e . e) = 2 [[I, -I], [-I, I]].
  const double e[3] = {x[3] - x[0], x[4] - x[1], x[5] - x[2]};
  const double ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
  const double len = std::sqrt(ee), d1 = 0.5 / len;
  double G[6];
  for (int r = 0; r < 3; ++r) G[r] = -2.0 * e[r], G[3 + r] = 2.0 * e[r];
  LocalConstraint<1, 6> out;
  out.dofs = d;
  out.value[0] = len - rest_length;
  if (order == ConstraintOrder::Value) return out;
  for (int a = 0; a < 6; ++a) out.gradient(0, a) = d1 * G[a];
  if (order == ConstraintOrder::Gradient) return out;
  const double d2 = -0.25 / (len * ee);
  auto& H = out.hessian[0];
  for (int b = 0; b < 6; ++b)
    for (int a = b; a < 6; ++a) {
      const double h2 = a == b ? 2.0 : a == b + 3 ? -2.0 : 0.0;
      H(a, b) = H(b, a) = d1 * h2 + (d2 * G[b]) * G[a];
    }
  return out;
}

LocalConstraint<1, 6> plane(const ReferenceRod& rod, std::span<const double> q, int j, const Vec3& normal,
                            ConstraintOrder order) {
  check_edge(rod, j, "plane");
  std::array<LocalDof, 6> d{};
  std::array<double, 6> x{};
  for (int r = 0; r < 6; ++r) d[r] = {0, 3 * j + r}, x[r] = q[3 * j + r];
  return local_constraint<1, 6>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    const V3<T> e{{v[3] - v[0], v[4] - v[1], v[5] - v[2]}};
    return std::array<T, 1>{dot(e, refrod::v3(normal))};
  });
}

LocalConstraint<1, 7> end_frame_alignment(const ReferenceRod& rod, std::span<const double> q, int j,
                                          const Vec3& target, ConstraintOrder order) {
  check_edge(rod, j, "end_frame_alignment");
  std::array<LocalDof, 7> d{};
  std::array<double, 7> x{};
  for (int r = 0; r < 6; ++r) d[r] = {0, 3 * j + r}, x[r] = q[3 * j + r];
  d[6] = {0, rod.theta_dof(j)};
  x[6] = q[rod.theta_dof(j)];
  const Vec3 tr = rod.frames().tangent[j], ar = rod.frames().director[j];
  return local_constraint<1, 7>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    const V3<T> x0{{v[0], v[1], v[2]}}, x1{{v[3], v[4], v[5]}};
    return std::array<T, 1>{refrod::alignment_value(x0, x1, v[6], tr, ar, target)};
  });
}

LocalConstraint<1, 4> end_frame_alignment_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                                  const Vec3& target, ConstraintOrder order) {
  check_edge(rod, j, "end_frame_alignment_of_edge");
  std::array<LocalDof, 4> d{};
  for (int r = 0; r < 4; ++r) d[r] = {0, r};
  const std::array<double, 4> x{e[0], e[1], e[2], theta};
  const Vec3 tr = rod.frames().tangent[j], ar = rod.frames().director[j];
  return local_constraint<1, 4>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    const V3<T> zero{}, e1{{v[0], v[1], v[2]}};  // alignment_value takes the edge as x1 - x0
    return std::array<T, 1>{refrod::alignment_value(zero, e1, v[3], tr, ar, target)};
  });
}

LocalConstraint<3, 4> panel_normal_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                           ConstraintOrder order) {
  check_edge(rod, j, "panel_normal_of_edge");
  std::array<LocalDof, 4> d{};
  for (int r = 0; r < 4; ++r) d[r] = {0, r};
  const std::array<double, 4> x{e[0], e[1], e[2], theta};
  const Vec3 tr = rod.frames().tangent[j], ar = rod.frames().director[j];
  return local_constraint<3, 4>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    const auto f = refrod::edge_frame(V3<T>{{v[0], v[1], v[2]}}, v[3], tr, ar);
    return std::array<T, 3>{f.m2[0], f.m2[1], f.m2[2]};
  });
}

LocalConstraint<2, 10> overlap_paper(const ReferenceRod& top, std::span<const double> q_top, int p,
                                     std::span<const double> q_bottom, int l, double d, ConstraintOrder order) {
  if (p < 0 || p > top.edges()) throw std::out_of_range("overlap_paper: top vertex out of range");
  const int e = std::min(p, top.edges() - 1);
  std::array<double, 10> x{};
  const auto dofs = overlap_dofs(top, e, l, x, q_top, q_bottom);
  return local_constraint<2, 10>(dofs, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    V3<T> D, m2;
    overlap_geometry(top, p, e, v, D, m2);
    return overlap_kernel::paper_rows(D, m2, d);
  });
}

LocalConstraint<3, 10> overlap_vector(const ReferenceRod& top, std::span<const double> q_top, int p,
                                      std::span<const double> q_bottom, int l, double d, ConstraintOrder order) {
  if (p < 0 || p > top.edges()) throw std::out_of_range("overlap_vector: top vertex out of range");
  const int e = std::min(p, top.edges() - 1);
  std::array<double, 10> x{};
  const auto dofs = overlap_dofs(top, e, l, x, q_top, q_bottom);
  return local_constraint<3, 10>(dofs, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    V3<T> D, m2;
    overlap_geometry(top, p, e, v, D, m2);
    return overlap_kernel::vector_rows(D, m2, d);
  });
}

namespace {

// Top x_k .. x_{k+2}, theta^k, theta^{k+1}, bottom x_l, x_{l+1}.
std::array<LocalDof, 17> interpolated_overlap_dofs(const ReferenceRod& top, const MaterialPoint& pt,
                                                   const MaterialPoint& pb, std::array<double, 17>& values,
                                                   std::span<const double> q_top, std::span<const double> q_bottom) {
  std::array<LocalDof, 17> d{};
  const int k = pt.first_director;
  for (int r = 0; r < 9; ++r) d[r] = {0, 3 * k + r}, values[r] = q_top[3 * k + r];
  for (int i = 0; i < 2; ++i) d[9 + i] = {0, top.theta_dof(k + i)}, values[9 + i] = q_top[top.theta_dof(k + i)];
  for (int r = 0; r < 6; ++r) d[11 + r] = {1, 3 * pb.edge + r}, values[11 + r] = q_bottom[3 * pb.edge + r];
  return d;
}

// D and the interpolated m2 on the 17 variables above.
template <class T>
void interpolated_overlap_geometry(const ReferenceRod& top, const MaterialPoint& pt, const MaterialPoint& pb,
                                   const std::array<T, 17>& v, V3<T>& D, V3<T>& m2) {
  auto at = [&](int first) { return V3<T>{{v[first], v[first + 1], v[first + 2]}}; };
  const int k = pt.first_director, j = pt.edge - k;  // the position's edge, 0 or 1 past k
  const auto f0 = refrod::edge_frame(at(3) - at(0), v[9], top.frames().tangent[k], top.frames().director[k]);
  const auto f1 = refrod::edge_frame(at(6) - at(3), v[10], top.frames().tangent[k + 1], top.frames().director[k + 1]);
  m2 = overlap_kernel::interpolated_normal(f0.m2, f1.m2, pt.director_fraction);
  D = overlap_kernel::lerp(at(3 * j), at(3 * j + 3), pt.fraction) - overlap_kernel::lerp(at(11), at(14), pb.fraction);
}

template <int R>
LocalConstraint<R, 17> interpolated_overlap(const ReferenceRod& top, std::span<const double> q_top, double top_sigma,
                                            const ReferenceRod& bottom, std::span<const double> q_bottom,
                                            double bottom_sigma, double d, ConstraintOrder order) {
  const MaterialPoint pt = material_point(top_sigma, top.edges()), pb = material_point(bottom_sigma, bottom.edges());
  std::array<double, 17> x{};
  const auto dofs = interpolated_overlap_dofs(top, pt, pb, x, q_top, q_bottom);
  return local_constraint<R, 17>(dofs, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    V3<T> D, m2;
    interpolated_overlap_geometry(top, pt, pb, v, D, m2);
    if constexpr (R == 3) return overlap_kernel::vector_rows(D, m2, d);
    else return overlap_kernel::paper_rows(D, m2, d);
  });
}

}  // namespace

LocalConstraint<2, 17> interpolated_overlap_paper(const ReferenceRod& top, std::span<const double> q_top,
                                                  double top_sigma, const ReferenceRod& bottom,
                                                  std::span<const double> q_bottom, double bottom_sigma, double d,
                                                  ConstraintOrder order) {
  return interpolated_overlap<2>(top, q_top, top_sigma, bottom, q_bottom, bottom_sigma, d, order);
}

LocalConstraint<3, 17> interpolated_overlap_vector(const ReferenceRod& top, std::span<const double> q_top,
                                                   double top_sigma, const ReferenceRod& bottom,
                                                   std::span<const double> q_bottom, double bottom_sigma, double d,
                                                   ConstraintOrder order) {
  return interpolated_overlap<3>(top, q_top, top_sigma, bottom, q_bottom, bottom_sigma, d, order);
}

LocalConstraint<3, 8> interpolated_panel_normal_of_edges(const ReferenceRod& rod, const Vec3& ek, double theta_k,
                                                         const Vec3& ek1, double theta_k1, int k, double w,
                                                         ConstraintOrder order) {
  check_edge(rod, k, "interpolated_panel_normal_of_edges");
  check_edge(rod, k + 1, "interpolated_panel_normal_of_edges");
  std::array<LocalDof, 8> d{};
  for (int r = 0; r < 8; ++r) d[r] = {0, r};
  const std::array<double, 8> x{ek[0], ek[1], ek[2], theta_k, ek1[0], ek1[1], ek1[2], theta_k1};
  return local_constraint<3, 8>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    const auto f0 = refrod::edge_frame(V3<T>{{v[0], v[1], v[2]}}, v[3], rod.frames().tangent[k], rod.frames().director[k]);
    const auto f1 =
        refrod::edge_frame(V3<T>{{v[4], v[5], v[6]}}, v[7], rod.frames().tangent[k + 1], rod.frames().director[k + 1]);
    const auto m2 = overlap_kernel::interpolated_normal(f0.m2, f1.m2, w);
    return std::array<T, 3>{m2[0], m2[1], m2[2]};
  });
}

}  // namespace iss
