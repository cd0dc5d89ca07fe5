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
//   position  x(sigma) = (1 - a) x_j + a x_{j+1},            j = edge, a = fraction;
//   normal    m2(sigma) = normalize((1 - b) m2^k + b m2^{k+1}), k = first_director, b = director_fraction,
// the panel normal interpolated between the midpoints of edges k and k + 1 (sigma = k + 1/2 + b), where
// the discrete directors live. Both interpolations are second-order accurate, so the constraint's
// location and its director converge with the edge count instead of jumping with it.
struct MaterialPoint {
  double sigma = 0;
  int edge = 0;
  double fraction = 0;
  int first_director = 0;
  double director_fraction = 0;
};

// The material point at sigma on a strand of `edges` edges. sigma must lie within [1/2, n - 1/2],
// between the first and the last edge midpoint (std::invalid_argument otherwise).
MaterialPoint material_point(double sigma, int edges);

namespace overlap_kernel {

template <class T>
refrod::V3<T> lerp(const refrod::V3<T>& a, const refrod::V3<T>& b, double w) {
  return a * (1.0 - w) + b * w;
}

// The unit panel normal between two edges' normals.
template <class T>
refrod::V3<T> interpolated_normal(const refrod::V3<T>& m2a, const refrod::V3<T>& m2b, double w) {
  using std::sqrt;
  const refrod::V3<T> m = lerp(m2a, m2b, w);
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

}  // namespace overlap_kernel
}  // namespace iss
