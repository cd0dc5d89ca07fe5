#pragma once
// The overlap of stage III (docs/model.md, "III. Interlaced"), written once on local geometry and
// templated on the scalar: double evaluates it, the jets of jets.hpp differentiate the same code, so
// every parametrisation (Bishop frames in constraints.cpp, reference frames in
// reference_constraints.cpp) gets its values, Jacobians and, where asked, Hessians from these lines.
#include <array>
#include <cmath>

#include "iss/small_vector.hpp"

namespace iss {

// A material point of a strand with n edges at coordinate sigma = s / e-bar (s its arc length from
// x_0), in the interpolated crossing rule (docs/accuracy.md, "Crossings at material points"):
//   position  x(sigma) = sum_a w_a x_{v+a},              a = 0 .. 3,
//   normal    m2(sigma) = normalize(sum_a u_a m2^{k+a}),  a = 0 .. 3,
// cubic Lagrange interpolation through the four vertices around sigma (v = first_vertex) and through
// the four edge midpoints around it (k = first_director, edge k + a's midpoint at sigma = k + a + 1/2),
// where the discrete directors live; near an end the window keeps its four nodes and shifts inwards.
// Cubic, not linear: a linear interpolant's error, (1/2) f (1 - f) h^2 x'' with f the point's fraction
// of its edge, is O(h^2) like the energy's but with a coefficient that changes irregularly with the
// edge count (f does), which would spoil the energy's clean second order under refinement; the
// cubic's error is O(h^4).
struct MaterialPoint {
  double sigma = 0;
  int edge = 0;  // the edge holding the point (its first vertex)
  int first_vertex = 0;
  std::array<double, 4> vertex_weights{};
  int first_director = 0;
  std::array<double, 4> director_weights{};
};

// The material point at sigma on a strand of `edges` edges. sigma must lie within [1/2, n - 1/2],
// between the first and the last edge midpoint, and the strand needs at least 4 edges
// (std::invalid_argument otherwise).
MaterialPoint material_point(double sigma, int edges);

namespace overlap_kernel {

// sum_a w_a p_a.
template <class T>
refrod::V3<T> combine(const std::array<refrod::V3<T>, 4>& p, const std::array<double, 4>& w) {
  return p[0] * w[0] + p[1] * w[1] + p[2] * w[2] + p[3] * w[3];
}

// The unit panel normal interpolated between four edges' normals.
template <class T>
refrod::V3<T> interpolated_normal(const std::array<refrod::V3<T>, 4>& m2, const std::array<double, 4>& w) {
  using std::sqrt;
  const refrod::V3<T> m = combine(m2, w);
  return m * (1.0 / sqrt(dot(m, m)));
}

// "top over bottom" with D = x_top - x_bottom and m2 the top's panel normal there, offset d:
// vector form D - d m2 (3 rows), paper form (|D|^2 - d^2) / (2 d) and D . m2 - d (docs/model.md).
template <class T>
std::array<T, 3> vector_rows(const refrod::V3<T>& D, const refrod::V3<T>& m2, double d) {
  const refrod::V3<T> c = D - m2 * d;
  return {c[0], c[1], c[2]};
}
template <class T>
std::array<T, 2> paper_rows(const refrod::V3<T>& D, const refrod::V3<T>& m2, double d) {
  return {(dot(D, D) - d * d) * (1.0 / (2.0 * d)), dot(D, m2) - d};
}
// The form with R rows: vector (3) or paper (2).
template <int R, class T>
std::array<T, R> rows(const refrod::V3<T>& D, const refrod::V3<T>& m2, double d) {
  static_assert(R == 2 || R == 3);
  if constexpr (R == 3) return vector_rows(D, m2, d);
  else return paper_rows(D, m2, d);
}

}  // namespace overlap_kernel
}  // namespace iss
