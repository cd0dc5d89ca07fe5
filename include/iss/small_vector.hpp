#pragma once
// A 3-vector of any scalar type (double, or the jets of jets.hpp), with the few operations the
// templated kernels need (reference_rod.hpp, overlap_kernels.hpp, alignment_kernel.hpp): the same
// code evaluates a quantity in double and differentiates it exactly.
#include "iss/geometry.hpp"

namespace iss::refrod {

inline double value(double x) { return x; }

template <class T>
struct V3 {
  T c[3];
  const T& operator[](int i) const { return c[i]; }
  T& operator[](int i) { return c[i]; }
};
inline V3<double> v3(const Vec3& v) { return {{v[0], v[1], v[2]}}; }

template <class A, class B>
auto operator+(const V3<A>& p, const V3<B>& q) {
  return V3<decltype(p[0] + q[0])>{{p[0] + q[0], p[1] + q[1], p[2] + q[2]}};
}
template <class A, class B>
auto operator-(const V3<A>& p, const V3<B>& q) {
  return V3<decltype(p[0] - q[0])>{{p[0] - q[0], p[1] - q[1], p[2] - q[2]}};
}
template <class A, class S>
auto operator*(const V3<A>& p, const S& s) {
  return V3<decltype(p[0] * s)>{{p[0] * s, p[1] * s, p[2] * s}};
}
template <class A, class B>
auto dot(const V3<A>& p, const V3<B>& q) {
  return p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
}
template <class A, class B>
auto cross(const V3<A>& p, const V3<B>& q) {
  return V3<decltype(p[1] * q[2] - p[2] * q[1])>{
      {p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]}};
}

}  // namespace iss::refrod
