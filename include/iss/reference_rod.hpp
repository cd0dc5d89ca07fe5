#pragma once
// One strand in the second parametrisation: reference frames transported in time (Bergou et al.
// 2010, Discrete Viscous Threads), with exact, banded Hessians.
//
// Same DOF layout and RodParameters as BishopRod (q = [x_0 .. x_n (3 each), theta^0 .. theta^{n-1}];
// reference_tangent / reference_director are not used). Each edge j carries a reference frame
// (t-hat^j, a-hat^j), fixed for a whole solve. At the current vertices
//   a^j  = P(t-hat^j -> t^j) a-hat^j       (time-parallel transport, geometry.hpp's formula)
//   b^j  = t^j x a^j,  m1^j = cos(theta^j) a^j + sin(theta^j) b^j,  m2^j = t^j x m1^j.
// Reference twist at vertex i: m_i = signed angle about t^i from P_i(a^{i-1}) to a^i, P_i the space
// transport t^{i-1} -> t^i. atan2 alone would jump by 2 pi; m_i is taken as the branch nearest the
// value stored with the frames (ReferenceFrames::twist), so it is smooth as long as it stays within
// pi of it. Twist tau_i = theta^i - theta^{i-1} + m_i, the same discrete twist as free_energy.hpp's.
// Every energy term at vertex i then depends on (x_{i-1}, x_i, x_{i+1}, theta^{i-1}, theta^i) only:
// the Hessian is banded. Gradient and Hessian come from forward-mode automatic differentiation
// with fixed-size derivative vectors (jets.hpp; the energy in reference_stencils.cpp, the constraints
// in reference_constraints.cpp): constraints differentiate the templated
// kernels below directly; the energy is differentiated in layers (an edge's frame in its own 3
// variables, the reference twist and curvature terms in the stencil's 6 edge components, the
// angles last), an algebraically equal rearrangement of vertex_energy, which energy() evaluates.
// No closed-form derivative of the reference twist is assumed. energy_gradient_hessian and
// add_energy_hessian take a faster route to the same values (edge layer shared by neighbouring
// stencils, angle layer written out by hand); vertex_stencil keeps the all-jet path as their check. The holonomy-like gradient
// (grad m_i = -grad psi_i, rod.cpp's psi) is exact only where the frames were set: checked against
// finite differences it is right to 1e-10 there, off by 5e-2 (relative) after vertex moves of
// 0.01 e-bar and by 0.8 after 0.15 e-bar, so it cannot serve a solve with frames fixed.
//
// The time-parallel transport is undefined for t^j = -t-hat^j; for large motions re-base the frames
// (reference_frames_at) between solves, which changes neither theta nor the energy.
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <span>
#include <vector>

#include "iss/alignment_kernel.hpp"
#include "iss/free_energy.hpp"
#include "iss/geometry.hpp"
#include "iss/problem.hpp"
#include "iss/rod.hpp"
#include "iss/small_vector.hpp"

namespace iss {

struct ReferenceFrames {
  std::vector<Vec3> tangent;   // t-hat^j, unit, one per edge
  std::vector<Vec3> director;  // a-hat^j, unit, perpendicular to t-hat^j
  // Reference twist of the frames themselves at vertex i (the branch m_i is unwrapped against);
  // size n + 1, [0] and [n] unused.
  std::vector<double> twist;
};

// Frames from tangents and directors (normalised, director projected perpendicular to its tangent);
// the stored twist is the reference twist of these frames, in (-pi, pi].
ReferenceFrames make_reference_frames(const std::vector<Vec3>& tangents, const std::vector<Vec3>& directors);
// t-hat^j = t^j, a-hat^j = u^j of a Bishop state: at that point the angles equal the Bishop theta and
// the reference twist vanishes.
ReferenceFrames reference_frames_from_bishop(const RodState& s);

// Energy data of one interior vertex: the reference frames of its two edges and its stored twist.
struct VertexReference {
  Vec3 t0, a0, t1, a1;  // edges i-1 and i
  double twist = 0;
};

class ReferenceRod : public StrandLayout {
 public:
  ReferenceRod(const RodParameters& p, ReferenceFrames frames);
  const RodParameters& parameters() const { return p_; }
  double voronoi_length() const { return 2.0 * p_.rest_edge_length; }

  const ReferenceFrames& frames() const { return f_; }
  void set_frames(ReferenceFrames f);  // same checks as the constructor; the structure is kept
  VertexReference vertex_reference(int i) const {
    return {f_.tangent[i - 1], f_.director[i - 1], f_.tangent[i], f_.director[i], f_.twist[i]};
  }

  // The 11 strand-local DOFs of vertex i's stencil, in increasing order:
  // x_{i-1} (3), x_i (3), x_{i+1} (3), theta^{i-1}, theta^i.
  std::array<int, 11> stencil_dofs(int i) const;
  // Lower triangle (row >= col) of the energy Hessian in strand-local DOF indices, fixed, banded:
  // the union of the interior vertices' stencils. Listed once at construction.
  const std::vector<SparsityEntry>& hessian_structure() const { return structure_; }
  // For stencil i (1 .. n-1): index into hessian_structure() of its local entry (a, b), a >= b,
  // packed row by row: k = a (a + 1) / 2 + b.
  const std::array<int, 66>& stencil_structure_index(int i) const { return stencil_index_[i]; }

 private:
  RodParameters p_;
  ReferenceFrames f_;
  std::vector<SparsityEntry> structure_;
  std::vector<std::array<int, 66>> stencil_index_;  // [0] unused
};

// ---------------------------------------------------------------------------------------------
// Energy, gradient, Hessian of a strand. q has num_dofs entries.
RodEnergy energy(const ReferenceRod& rod, std::span<const double> q);
// grad (num_dofs) is overwritten; so is magnitudes when it is not empty: for every entry, the sum of
// the absolute values of the stencil terms it sums (for rounding estimates).
RodEnergy energy_and_gradient(const ReferenceRod& rod, std::span<const double> q, std::span<double> grad,
                              std::span<double> magnitudes = {});
// grad (num_dofs) and hess (hessian_structure().size(), in its order) are overwritten.
RodEnergy energy_gradient_hessian(const ReferenceRod& rod, std::span<const double> q, std::span<double> grad,
                                  std::span<double> hess);

// Adds scale times entry e of the energy Hessian (hessian_structure() order) to out[slot[e]] for
// every e with slot[e] >= 0 (slot has hessian_structure().size() entries); returns the energy. The
// same values as energy_gradient_hessian, for callers that need the Hessian only: no gradient, no
// intermediate array.
RodEnergy add_energy_hessian(const ReferenceRod& rod, std::span<const double> q, double scale,
                             std::span<const int> slot, std::span<double> out);

// The energy terms of one interior vertex i and their exact derivatives in the order of
// stencil_dofs(i); the Hessian is the full symmetric 11 x 11 matrix. Layered AD throughout: the
// independent reference of the fast path above, not used by it.
struct StencilDerivatives {
  RodEnergy energy;
  Eigen::Matrix<double, 11, 1> gradient;
  Eigen::Matrix<double, 11, 11> hessian;
};
StencilDerivatives vertex_stencil(const ReferenceRod& rod, std::span<const double> q, int i);

// ---------------------------------------------------------------------------------------------
// Edge-vector unknowns (docs/verdict.md): the same strand with its edges e^j = x_{j+1} - x_j as
// unknowns instead of its vertices, q_e = [e^0 .. e^{n-1} (3 each), theta^0 .. theta^{n-1}]. Vertex
// i's energy terms depend on (e^{i-1}, e^i, theta^{i-1}, theta^i) and are computed from the edge
// vectors themselves, never from differences of positions. Bending is then a second-order operator
// in the unknowns (condition ~ n^2) instead of a fourth-order one in the vertices (~ n^4), which is
// what lets a KKT matrix of a strand with 10^4 - 10^5 edges be factorised in double precision.
inline int edge_form_size(const ReferenceRod& rod) { return 4 * rod.edges(); }
struct EdgeStencil {
  RodEnergy energy;
  Eigen::Matrix<double, 8, 1> gradient;  // in (e^{i-1} (3), e^i (3), theta^{i-1}, theta^i)
  Eigen::Matrix<double, 8, 8> hessian;   // full, symmetric
};
RodEnergy energy_in_edges(const ReferenceRod& rod, std::span<const double> qe);
// grad (4 n) is overwritten; so is magnitudes when it is not empty: for every entry, the sum of the
// absolute values of the stencil terms it sums (for rounding estimates).
RodEnergy energy_gradient_in_edges(const ReferenceRod& rod, std::span<const double> qe, std::span<double> grad,
                                   std::span<double> magnitudes = {});
// Calls visit(i, stencil) for every interior vertex i (1 .. n-1), then, for each end with a support
// frame (RodParameters::support, the support clamp), once more with that support's stencil as a
// term of the vertex it joins (1 or n-1); returns the summed energy. The same numbers as
// energy_gradient_hessian's stencils before they are mapped onto the vertices.
RodEnergy for_each_edge_stencil(const ReferenceRod& rod, std::span<const double> qe,
                                const std::function<void(int, const EdgeStencil&)>& visit);
// The vertex of each stencil for_each_edge_stencil visits, in its order, none evaluated: what a
// pass that records only the Hessian's structure needs.
void for_each_edge_stencil_vertex(const ReferenceRod& rod, const std::function<void(int)>& visit);
// q (vertex form) <-> q_e; vertex_form needs the position of vertex 0.
std::vector<double> edge_form(const ReferenceRod& rod, std::span<const double> q);
std::vector<double> vertex_form(const ReferenceRod& rod, std::span<const double> qe, const Vec3& base);

// Reference twist m_i and twist tau_i at interior vertex i.
double reference_twist(const ReferenceRod& rod, std::span<const double> q, int i);
double twist(const ReferenceRod& rod, std::span<const double> q, int i);

// ---------------------------------------------------------------------------------------------
// Conversions.
// Vertices and m1 directors at q, for geometry_energy or bishop_dofs_from_geometry.
StrandGeometry strand_geometry(const ReferenceRod& rod, std::span<const double> q);
// Angles reproducing the given directors on the given vertices with the rod's frames. theta^0 is the
// branch nearest theta0_hint; later angles are unwrapped so that every twist is in [-pi, pi], as
// discrete_twist has it. Returns the full q.
std::vector<double> dofs_from_geometry(const ReferenceRod& rod, const std::vector<Vec3>& vertices,
                                       const std::vector<Vec3>& directors, double theta0_hint = 0.0);
// New frames at the point q: t-hat^j = t^j, a-hat^j = a^j, stored twist = the current (unwrapped)
// reference twist. With them the same q describes the same geometry and energy.
ReferenceFrames reference_frames_at(const ReferenceRod& rod, std::span<const double> q);

// ---------------------------------------------------------------------------------------------
// Constraints, each on its own small stencil. dofs name strand-local DOF indices; `strand` is 0 for
// the constrained strand (the top strand of an overlap) and 1 for an overlap's bottom strand.
// gradient row r is dc_r/d(dofs); hessian[r] the full symmetric matrix of c_r.
struct LocalDof {
  int strand, index;
};
// How much of a LocalConstraint to compute: a back-end asks for values and Jacobians far more often
// than for Hessians. Value leaves gradient and hessian unset, Gradient leaves hessian unset; the
// members that are set are the same numbers, bit for bit, whatever the order.
enum class ConstraintOrder { Value, Gradient, Hessian };
template <int Rows, int N>
struct LocalConstraint {
  static constexpr int rows = Rows, size = N;
  std::array<LocalDof, N> dofs;
  Eigen::Matrix<double, Rows, 1> value;
  Eigen::Matrix<double, Rows, N> gradient;
  std::array<Eigen::Matrix<double, N, N>, Rows> hessian;
};

// |e^j| - rest_length; dofs x_j, x_{j+1}.
LocalConstraint<1, 6> edge_length(const ReferenceRod& rod, std::span<const double> q, int edge, double rest_length,
                                  ConstraintOrder order = ConstraintOrder::Hessian);
// n . (x_{j+1} - x_j); dofs x_j, x_{j+1}. Linear.
LocalConstraint<1, 6> plane(const ReferenceRod& rod, std::span<const double> q, int edge, const Vec3& normal,
                            ConstraintOrder order = ConstraintOrder::Hessian);
// 2 tan(phi/2), phi the angle from the unit target d to m1^j: zero only when m1^j = d (radians to first
// order; the sine alone would also vanish at m1^j = -d); dofs x_j,
// x_{j+1}, theta^j. Local in this parametrisation.
LocalConstraint<1, 7> end_frame_alignment(const ReferenceRod& rod, std::span<const double> q, int edge,
                                          const Vec3& target, ConstraintOrder order = ConstraintOrder::Hessian);
// Overlap of the top strand's vertex p over the bottom strand's vertex l at offset d, D = x_p - x_l,
// m2 of the top strand's edge e = min(p, n-1) (x_p is x_e or x_{e+1}). dofs: top x_e, x_{e+1},
// theta^e, bottom x_l. Paper form: rows (|D|^2 - d^2) / (2d) and D . m2^e - d.
LocalConstraint<2, 10> overlap_paper(const ReferenceRod& top, std::span<const double> q_top, int p,
                                     std::span<const double> q_bottom, int l, double d,
                                     ConstraintOrder order = ConstraintOrder::Hessian);
// Regular form: D - d m2^e (3 rows).
LocalConstraint<3, 10> overlap_vector(const ReferenceRod& top, std::span<const double> q_top, int p,
                                      std::span<const double> q_bottom, int l, double d,
                                      ConstraintOrder order = ConstraintOrder::Hessian);
// Overlap at material points (the interpolated crossing rule, overlap_kernels.hpp): the top strand's
// point at coordinate top_sigma over the bottom strand's at bottom_sigma, D their interpolated
// positions' difference, m2 the top's panel normal interpolated between its edges k .. k+3 there
// (k = MaterialPoint::first_director). dofs: top x_k .. x_{k+4}, theta^k .. theta^{k+3}, bottom
// x_v .. x_{v+3} (v = MaterialPoint::first_vertex of its point).
LocalConstraint<2, 31> interpolated_overlap_paper(const ReferenceRod& top, std::span<const double> q_top,
                                                  double top_sigma, const ReferenceRod& bottom,
                                                  std::span<const double> q_bottom, double bottom_sigma, double d,
                                                  ConstraintOrder order = ConstraintOrder::Hessian);
LocalConstraint<3, 31> interpolated_overlap_vector(const ReferenceRod& top, std::span<const double> q_top,
                                                   double top_sigma, const ReferenceRod& bottom,
                                                   std::span<const double> q_bottom, double bottom_sigma, double d,
                                                   ConstraintOrder order = ConstraintOrder::Hessian);

// The same kernels in edge-vector unknowns, on one edge j from its vector e and angle theta; dofs
// are {0, 0 .. 3} for (e (3), theta).
LocalConstraint<1, 4> end_frame_alignment_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                                  const Vec3& target, ConstraintOrder order = ConstraintOrder::Hessian);
// The panel normal m2^j (3 rows), which the overlap constraints need.
LocalConstraint<3, 4> panel_normal_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                           ConstraintOrder order = ConstraintOrder::Hessian);
// The panel normal interpolated between edges k .. k+3 with weights w (overlap_kernels.hpp), from
// their vectors and angles; dofs {0, 0 .. 15} for (e^{k+a}, theta^{k+a}), a = 0 .. 3.
LocalConstraint<3, 16> interpolated_panel_normal_of_edges(const ReferenceRod& rod, const std::array<Vec3, 4>& edges,
                                                          const std::array<double, 4>& thetas, int k,
                                                          const std::array<double, 4>& weights,
                                                          ConstraintOrder order = ConstraintOrder::Hessian);

// ---------------------------------------------------------------------------------------------
// The templated kernels (any scalar with +, -, *, / against double and itself, and sqrt, sin, cos,
// atan2 found by argument-dependent lookup; double instantiates them for plain evaluation).
namespace refrod {

// P(t0 -> t1) u, the same formula as geometry.hpp's parallel_transport.
template <class U, class A, class B>
auto transport(const V3<U>& u, const V3<A>& t0, const V3<B>& t1) {
  const auto b = cross(t0, t1);
  const auto c = dot(t0, t1);
  return u * c + cross(b, u) + b * (dot(b, u) / (1.0 + c));
}

// Tangent t = e / |e|, transported reference director a = P(t_ref -> t) a_ref, and b = t x a.
template <class T>
struct EdgeReference {
  V3<T> t, a, b;
};
template <class T>
EdgeReference<T> edge_reference(const V3<T>& e, const Vec3& t_ref, const Vec3& a_ref) {
  using std::sqrt;
  const T len = sqrt(dot(e, e));
  const V3<T> t = e * (1.0 / len);
  const V3<T> a = transport(v3(a_ref), v3(t_ref), t);
  return {t, a, cross(t, a)};
}

template <class T>
struct EdgeFrame {
  V3<T> t, a, m1, m2;
};
// Material frame of an edge with vector e and angle theta against its fixed reference (t_ref, a_ref):
// m1 = cos(theta) a + sin(theta) b, m2 = t x m1.
template <class T>
EdgeFrame<T> edge_frame(const V3<T>& e, const T& theta, const Vec3& t_ref, const Vec3& a_ref) {
  using std::cos;
  using std::sin;
  const EdgeReference<T> r = edge_reference(e, t_ref, a_ref);
  const T c = cos(theta), s = sin(theta);
  const V3<T> m1 = r.a * c + r.b * s;
  return {r.t, r.a, m1, cross(r.t, m1)};
}

// Reference twist at a vertex: signed angle about t1 from P(t0 -> t1) a0 to a1, on the branch
// nearest `branch`. Depends on the vertex's two edge vectors only (not on the angles).
template <class T>
T reference_twist(const V3<T>& t0, const V3<T>& a0, const V3<T>& t1, const V3<T>& a1, double branch) {
  using std::atan2;
  const V3<T> p = transport(a0, t0, t1);
  const T raw = atan2(dot(cross(p, a1), t1), dot(p, a1));
  const double two_pi = 2.0 * std::numbers::pi;
  return raw + two_pi * std::round((branch - value(raw)) / two_pi);
}

// Energy curvature binormal 2 e0 x e1 / (e-bar^2 + e0 . e1), rest lengths in the denominator.
template <class T>
V3<T> curvature_binormal(const V3<T>& e0, const V3<T>& e1, double rest_length) {
  return cross(e0, e1) * (2.0 / (rest_length * rest_length + dot(e0, e1)));
}

// Vertex energy from its invariants. With P = kb . a, Q = kb . b of an edge (angle-free) and
// m1 = c a + s b, m2 = t x m1 = c b - s a (t, a, b orthonormal):
//   kb . m2 = c Q - s P = omega_1,   kb . m1 = c P + s Q = -omega_2,
// tau = theta^i - theta^{i-1} + m. The angles enter only here.
template <class T, class U>
void vertex_energy_from_invariants(const U& P0, const U& Q0, const U& P1, const U& Q1, const U& m, const T& th0,
                                   const T& th1, double rest_length, const SectionStiffness& k, T& bending,
                                   T& twisting) {
  using std::cos;
  using std::sin;
  const T c0 = cos(th0), s0 = sin(th0), c1 = cos(th1), s1 = sin(th1);
  const T w01 = c0 * Q0 - s0 * P0, w02 = c0 * P0 + s0 * Q0;
  const T w11 = c1 * Q1 - s1 * P1, w12 = c1 * P1 + s1 * Q1;
  const double lbar = 2.0 * rest_length;
  bending = (w01 * w01 * k.B1 + w02 * w02 * k.B2 + w11 * w11 * k.B1 + w12 * w12 * k.B2) * (1.0 / (2.0 * lbar));
  const T tau = th1 - th0 + m;
  twisting = tau * tau * (k.beta / lbar);
}

// Bending and twisting energy of interior vertex i from its edges e^{i-1}, e^i and angles.
template <class T>
void vertex_energy(const V3<T>& e0, const V3<T>& e1, const T& th0, const T& th1, const VertexReference& r,
                   double rest_length, const SectionStiffness& k, T& bending, T& twisting) {
  const EdgeReference<T> f0 = edge_reference(e0, r.t0, r.a0), f1 = edge_reference(e1, r.t1, r.a1);
  const T m = reference_twist(f0.t, f0.a, f1.t, f1.a, r.twist);
  const V3<T> kb = curvature_binormal(e0, e1, rest_length);
  vertex_energy_from_invariants(dot(kb, f0.a), dot(kb, f0.b), dot(kb, f1.a), dot(kb, f1.b), m, th0, th1,
                                rest_length, k, bending, twisting);
}

// The end-frame alignment (alignment_kernel.hpp) of an edge x0 -> x1 with angle theta.
template <class T>
T alignment_value(const V3<T>& x0, const V3<T>& x1, const T& theta, const Vec3& t_ref, const Vec3& a_ref,
                  const Vec3& d) {
  const EdgeFrame<T> f = edge_frame(x1 - x0, theta, t_ref, a_ref);
  return alignment_kernel::end_frame_alignment(f.t, f.m1, d);
}

}  // namespace refrod
}  // namespace iss
