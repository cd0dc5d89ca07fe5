// The constraints on reference-frame strands (edge length, plane, end frame, panel normal, overlap),
// each a small function of its local variables differentiated with the jets (reference_rod.hpp).
#include "iss/reference_rod.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "iss/alignment_kernel.hpp"
#include "iss/jets.hpp"
#include "iss/overlap_kernels.hpp"

namespace iss {

using refrod::V3;
using refrod::ad::Jet1;
using refrod::ad::Jet2;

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

namespace {

// A function f of edge j's frame, from the edge's vector e and angle theta (local numbers 0 .. 3).
template <int R, class F>
LocalConstraint<R, 4> of_edge_frame(const ReferenceRod& rod, const Vec3& e, double theta, int j, ConstraintOrder order,
                                    const char* what, F&& f) {
  check_edge(rod, j, what);
  std::array<LocalDof, 4> d{};
  for (int r = 0; r < 4; ++r) d[r] = {0, r};
  const std::array<double, 4> x{e[0], e[1], e[2], theta};
  const Vec3 tr = rod.frames().tangent[j], ar = rod.frames().director[j];
  return local_constraint<R, 4>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    return f(refrod::edge_frame(V3<T>{{v[0], v[1], v[2]}}, v[3], tr, ar));
  });
}

}  // namespace

LocalConstraint<1, 4> end_frame_alignment_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                                  const Vec3& target, ConstraintOrder order) {
  return of_edge_frame<1>(rod, e, theta, j, order, "end_frame_alignment_of_edge", [&](const auto& f) {
    return std::array{alignment_kernel::end_frame_alignment(f.t, f.m1, target)};
  });
}

LocalConstraint<3, 4> panel_normal_of_edge(const ReferenceRod& rod, const Vec3& e, double theta, int j,
                                           ConstraintOrder order) {
  return of_edge_frame<3>(rod, e, theta, j, order, "panel_normal_of_edge",
                          [](const auto& f) { return std::array{f.m2[0], f.m2[1], f.m2[2]}; });
}

namespace {

// The nearest-vertex overlap's R rows (overlap_kernels.hpp) on its 10 local variables; `what` names
// the public function in messages.
template <int R>
LocalConstraint<R, 10> nearest_vertex_overlap(const ReferenceRod& top, std::span<const double> q_top, int p,
                                              std::span<const double> q_bottom, int l, double d, ConstraintOrder order,
                                              const char* what) {
  if (p < 0 || p > top.edges()) throw std::out_of_range(std::string(what) + ": top vertex out of range");
  const int e = std::min(p, top.edges() - 1);
  std::array<double, 10> x{};
  const auto dofs = overlap_dofs(top, e, l, x, q_top, q_bottom);
  return local_constraint<R, 10>(dofs, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    V3<T> D, m2;
    overlap_geometry(top, p, e, v, D, m2);
    return overlap_kernel::rows<R>(D, m2, d);
  });
}

}  // namespace

LocalConstraint<2, 10> overlap_paper(const ReferenceRod& top, std::span<const double> q_top, int p,
                                     std::span<const double> q_bottom, int l, double d, ConstraintOrder order) {
  return nearest_vertex_overlap<2>(top, q_top, p, q_bottom, l, d, order, "overlap_paper");
}

LocalConstraint<3, 10> overlap_vector(const ReferenceRod& top, std::span<const double> q_top, int p,
                                      std::span<const double> q_bottom, int l, double d, ConstraintOrder order) {
  return nearest_vertex_overlap<3>(top, q_top, p, q_bottom, l, d, order, "overlap_vector");
}

namespace {

// Top x_k .. x_{k+2}, theta^k, theta^{k+1}, bottom x_l, x_{l+1}.
// The interpolated overlap's 31 local variables: the top's vertices x_k .. x_{k+4} and angles
// theta^k .. theta^{k+3} (its four interpolation edges k .. k+3, which contain the interpolation
// vertices), the bottom's four interpolation vertices.
constexpr int kInterpolatedLocal = 31;
std::array<LocalDof, kInterpolatedLocal> interpolated_overlap_dofs(const ReferenceRod& top, const MaterialPoint& pt,
                                                                   const MaterialPoint& pb,
                                                                   std::array<double, kInterpolatedLocal>& values,
                                                                   std::span<const double> q_top,
                                                                   std::span<const double> q_bottom) {
  std::array<LocalDof, kInterpolatedLocal> d{};
  const int k = pt.first_director;
  for (int r = 0; r < 15; ++r) d[r] = {0, 3 * k + r}, values[r] = q_top[3 * k + r];
  for (int i = 0; i < 4; ++i) d[15 + i] = {0, top.theta_dof(k + i)}, values[15 + i] = q_top[top.theta_dof(k + i)];
  for (int r = 0; r < 12; ++r) d[19 + r] = {1, 3 * pb.first_vertex + r}, values[19 + r] = q_bottom[3 * pb.first_vertex + r];
  return d;
}

// D and the interpolated m2 on the variables above.
template <class T>
void interpolated_overlap_geometry(const ReferenceRod& top, const MaterialPoint& pt, const MaterialPoint& pb,
                                   const std::array<T, kInterpolatedLocal>& v, V3<T>& D, V3<T>& m2) {
  auto at = [&](int first) { return V3<T>{{v[first], v[first + 1], v[first + 2]}}; };
  const int k = pt.first_director;
  std::array<V3<T>, 4> normals, xt, xb;
  for (int a = 0; a < 4; ++a) {
    normals[a] = refrod::edge_frame(at(3 * a + 3) - at(3 * a), v[15 + a], top.frames().tangent[k + a],
                                    top.frames().director[k + a])
                     .m2;
    xt[a] = at(3 * (pt.first_vertex - k + a));
    xb[a] = at(19 + 3 * a);
  }
  m2 = overlap_kernel::interpolated_normal(normals, pt.director_weights);
  D = overlap_kernel::combine(xt, pt.vertex_weights) - overlap_kernel::combine(xb, pb.vertex_weights);
}

template <int R>
LocalConstraint<R, kInterpolatedLocal> interpolated_overlap(const ReferenceRod& top, std::span<const double> q_top,
                                                            double top_sigma, const ReferenceRod& bottom,
                                                            std::span<const double> q_bottom, double bottom_sigma,
                                                            double d, ConstraintOrder order) {
  const MaterialPoint pt = material_point(top_sigma, top.edges()), pb = material_point(bottom_sigma, bottom.edges());
  std::array<double, kInterpolatedLocal> x{};
  const auto dofs = interpolated_overlap_dofs(top, pt, pb, x, q_top, q_bottom);
  return local_constraint<R, kInterpolatedLocal>(dofs, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    V3<T> D, m2;
    interpolated_overlap_geometry(top, pt, pb, v, D, m2);
    return overlap_kernel::rows<R>(D, m2, d);
  });
}

}  // namespace

LocalConstraint<2, 31> interpolated_overlap_paper(const ReferenceRod& top, std::span<const double> q_top,
                                                  double top_sigma, const ReferenceRod& bottom,
                                                  std::span<const double> q_bottom, double bottom_sigma, double d,
                                                  ConstraintOrder order) {
  return interpolated_overlap<2>(top, q_top, top_sigma, bottom, q_bottom, bottom_sigma, d, order);
}

LocalConstraint<3, 31> interpolated_overlap_vector(const ReferenceRod& top, std::span<const double> q_top,
                                                   double top_sigma, const ReferenceRod& bottom,
                                                   std::span<const double> q_bottom, double bottom_sigma, double d,
                                                   ConstraintOrder order) {
  return interpolated_overlap<3>(top, q_top, top_sigma, bottom, q_bottom, bottom_sigma, d, order);
}

LocalConstraint<3, 16> interpolated_panel_normal_of_edges(const ReferenceRod& rod, const std::array<Vec3, 4>& edges,
                                                          const std::array<double, 4>& thetas, int k,
                                                          const std::array<double, 4>& weights, ConstraintOrder order) {
  for (int a = 0; a < 4; ++a) check_edge(rod, k + a, "interpolated_panel_normal_of_edges");
  std::array<LocalDof, 16> d{};
  std::array<double, 16> x{};
  for (int a = 0; a < 4; ++a) {
    for (int c = 0; c < 3; ++c) x[4 * a + c] = edges[a][c];
    x[4 * a + 3] = thetas[a];
  }
  for (int r = 0; r < 16; ++r) d[r] = {0, r};
  return local_constraint<3, 16>(d, x, order, [&](const auto& v) {
    using T = std::decay_t<decltype(v[0])>;
    std::array<V3<T>, 4> normals;
    for (int a = 0; a < 4; ++a)
      normals[a] = refrod::edge_frame(V3<T>{{v[4 * a], v[4 * a + 1], v[4 * a + 2]}}, v[4 * a + 3],
                                      rod.frames().tangent[k + a], rod.frames().director[k + a])
                       .m2;
    const auto m2 = overlap_kernel::interpolated_normal(normals, weights);
    return std::array<T, 3>{m2[0], m2[1], m2[2]};
  });
}

}  // namespace iss
