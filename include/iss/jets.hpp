#pragma once
// Forward-mode automatic differentiation with fixed-size derivatives: Jet1 carries the gradient,
// Jet2 the gradient and the Hessian, each with respect to N seeded variables; Jet0 only the value,
// in the jets' own operations (a / b is a * (1 / b)), so its values are theirs bit for bit. The Hessian is
// symmetric and stored packed (lower triangle, column by column). Each operation applies the chain
// rule once; nothing is stored on a tape.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <type_traits>

#include "iss/small_vector.hpp"

namespace iss::refrod::ad {


struct NoInit {};

template <int N>
struct Jet0 {
  double v;
  Jet0() : v(0) {}
  Jet0(double c) : v(c) {}  // NOLINT: constants convert implicitly
  explicit Jet0(NoInit) {}
};

template <int N>
struct Jet1 {
  using Vec = Eigen::Matrix<double, N, 1>;
  double v;
  Vec g;
  Jet1() : v(0), g(Vec::Zero()) {}
  Jet1(double c) : v(c), g(Vec::Zero()) {}  // NOLINT: constants convert implicitly
  explicit Jet1(NoInit) {}
};

template <int N>
struct Jet2 {
  static constexpr int P = N * (N + 1) / 2;
  using Vec = Eigen::Matrix<double, N, 1>;
  using Packed = Eigen::Matrix<double, P, 1>;
  double v;
  Vec g;
  Packed h;
  Jet2() : v(0), g(Vec::Zero()), h(Packed::Zero()) {}
  Jet2(double c) : v(c), g(Vec::Zero()), h(Packed::Zero()) {}  // NOLINT
  explicit Jet2(NoInit) {}
  // Position of (i, j), i >= j, in h.
  static constexpr int index(int i, int j) { return j * N - j * (j - 1) / 2 + (i - j); }
  Eigen::Matrix<double, N, N> hessian() const {
    Eigen::Matrix<double, N, N> H;
    for (int j = 0, k = 0; j < N; ++j)
      for (int i = j; i < N; ++i, ++k) H(i, j) = H(j, i) = h[k];
    return H;
  }
};

// h += alpha u u^T and h += alpha (u w^T + w u^T), lower triangles.
template <int N>
inline void add_outer(typename Jet2<N>::Packed& h, double alpha, const Eigen::Matrix<double, N, 1>& u) {
  for (int j = 0, k = 0; j < N; ++j) {
    const double au = alpha * u[j];
    for (int i = j; i < N; ++i, ++k) h[k] += au * u[i];
  }
}
template <int N>
inline void add_outer(typename Jet2<N>::Packed& h, double alpha, const Eigen::Matrix<double, N, 1>& u,
                      const Eigen::Matrix<double, N, 1>& w) {
  for (int j = 0, k = 0; j < N; ++j) {
    const double au = alpha * u[j], aw = alpha * w[j];
    for (int i = j; i < N; ++i, ++k) h[k] += au * w[i] + aw * u[i];
  }
}

template <int N>
double value(const Jet0<N>& a) {
  return a.v;
}
template <int N>
double value(const Jet1<N>& a) {
  return a.v;
}
template <int N>
double value(const Jet2<N>& a) {
  return a.v;
}

// f(a) with f' = d1, f'' = d2 at a.v.
template <int N>
Jet0<N> chain(const Jet0<N>&, double f, double, double) {
  Jet0<N> r{NoInit{}};
  r.v = f;
  return r;
}
template <int N>
Jet1<N> chain(const Jet1<N>& a, double f, double d1, double) {
  Jet1<N> r{NoInit{}};
  r.v = f;
  r.g = d1 * a.g;
  return r;
}
template <int N>
Jet2<N> chain(const Jet2<N>& a, double f, double d1, double d2) {
  Jet2<N> r{NoInit{}};
  r.v = f;
  r.g = d1 * a.g;
  r.h = d1 * a.h;
  add_outer<N>(r.h, d2, a.g);
  return r;
}

// Sums, differences and products with constants (first and second order alike).
template <template <int> class J, int N>
J<N> operator+(const J<N>& a, const J<N>& b) {
  J<N> r{NoInit{}};
  r.v = a.v + b.v;
  if constexpr (requires { r.g; }) r.g = a.g + b.g;
  if constexpr (requires { r.h; }) r.h = a.h + b.h;
  return r;
}
template <template <int> class J, int N>
J<N> operator-(const J<N>& a, const J<N>& b) {
  J<N> r{NoInit{}};
  r.v = a.v - b.v;
  if constexpr (requires { r.g; }) r.g = a.g - b.g;
  if constexpr (requires { r.h; }) r.h = a.h - b.h;
  return r;
}
template <template <int> class J, int N>
J<N> operator*(const J<N>& a, double c) {
  J<N> r{NoInit{}};
  r.v = a.v * c;
  if constexpr (requires { r.g; }) r.g = a.g * c;
  if constexpr (requires { r.h; }) r.h = a.h * c;
  return r;
}
template <template <int> class J, int N>
J<N> operator-(const J<N>& a) {
  return a * -1.0;
}
template <template <int> class J, int N>
J<N> operator+(const J<N>& a, double c) {
  J<N> r = a;
  r.v += c;
  return r;
}
template <template <int> class J, int N>
J<N> operator+(double c, const J<N>& a) {
  return a + c;
}
template <template <int> class J, int N>
J<N> operator-(const J<N>& a, double c) {
  return a + (-c);
}
template <template <int> class J, int N>
J<N> operator-(double c, const J<N>& a) {
  return (-a) + c;
}
template <template <int> class J, int N>
J<N> operator*(double c, const J<N>& a) {
  return a * c;
}
template <template <int> class J, int N>
J<N> operator/(const J<N>& a, double c) {
  return a * (1.0 / c);
}

template <int N>
Jet0<N> operator*(const Jet0<N>& a, const Jet0<N>& b) {
  Jet0<N> r{NoInit{}};
  r.v = a.v * b.v;
  return r;
}
template <int N>
Jet1<N> operator*(const Jet1<N>& a, const Jet1<N>& b) {
  Jet1<N> r{NoInit{}};
  r.v = a.v * b.v;
  r.g = b.v * a.g + a.v * b.g;
  return r;
}
template <int N>
Jet2<N> operator*(const Jet2<N>& a, const Jet2<N>& b) {
  Jet2<N> r{NoInit{}};
  r.v = a.v * b.v;
  r.g = b.v * a.g + a.v * b.g;
  r.h = b.v * a.h + a.v * b.h;
  add_outer<N>(r.h, 1.0, a.g, b.g);
  return r;
}

template <template <int> class J, int N>
J<N> inverse(const J<N>& a) {
  const double i = 1.0 / a.v;
  return chain(a, i, -i * i, 2.0 * i * i * i);
}
template <template <int> class J, int N>
J<N> operator/(const J<N>& a, const J<N>& b) {
  return a * inverse(b);
}
template <template <int> class J, int N>
J<N> operator/(double c, const J<N>& b) {
  return inverse(b) * c;
}

template <template <int> class J, int N>
J<N> sqrt(const J<N>& a) {
  const double s = std::sqrt(a.v);
  return chain(a, s, 0.5 / s, -0.25 / (s * a.v));
}
template <template <int> class J, int N>
J<N> sin(const J<N>& a) {
  const double s = std::sin(a.v);
  return chain(a, s, std::cos(a.v), -s);
}
template <template <int> class J, int N>
J<N> cos(const J<N>& a) {
  const double c = std::cos(a.v);
  return chain(a, c, -std::sin(a.v), -c);
}

// atan2(y, x): dy = x / r2, dx = -y / r2; second derivatives yy = -2xy / r2^2, xx = 2xy / r2^2,
// xy = (y^2 - x^2) / r2^2.
template <int N>
Jet0<N> atan2(const Jet0<N>& y, const Jet0<N>& x) {
  Jet0<N> r{NoInit{}};
  r.v = std::atan2(y.v, x.v);
  return r;
}
template <int N>
Jet1<N> atan2(const Jet1<N>& y, const Jet1<N>& x) {
  const double r2 = x.v * x.v + y.v * y.v;
  Jet1<N> r{NoInit{}};
  r.v = std::atan2(y.v, x.v);
  r.g = (x.v / r2) * y.g - (y.v / r2) * x.g;
  return r;
}
template <int N>
Jet2<N> atan2(const Jet2<N>& y, const Jet2<N>& x) {
  const double r2 = x.v * x.v + y.v * y.v, r4 = r2 * r2;
  const double fy = x.v / r2, fx = -y.v / r2;
  const double fyy = -2.0 * x.v * y.v / r4, fxy = (y.v * y.v - x.v * x.v) / r4;
  Jet2<N> r{NoInit{}};
  r.v = std::atan2(y.v, x.v);
  r.g = fy * y.g + fx * x.g;
  r.h = fy * y.h + fx * x.h;
  add_outer<N>(r.h, fyy, y.g);
  add_outer<N>(r.h, -fyy, x.g);
  add_outer<N>(r.h, fxy, y.g, x.g);
  return r;
}

// Variable k of N, value v.
template <template <int> class J, int N>
J<N> seed(double v, int k) {
  J<N> r(v);
  if constexpr (requires { r.g; }) r.g[k] = 1.0;
  return r;
}

// A jet in M variables as a jet in N >= M variables: variable a becomes variable map[a]. map must
// be increasing (so lower-triangle entries stay lower).
template <int N, int M>
Jet1<N> lift(const Jet1<M>& a, const std::type_identity_t<std::array<int, M>>& map) {
  Jet1<N> r(a.v);
  for (int k = 0; k < M; ++k) r.g[map[k]] = a.g[k];
  return r;
}
template <int N, int M>
Jet2<N> lift(const Jet2<M>& a, const std::type_identity_t<std::array<int, M>>& map) {
  Jet2<N> r(a.v);
  for (int k = 0; k < M; ++k) r.g[map[k]] = a.g[k];
  for (int j = 0, k = 0; j < M; ++j)
    for (int i = j; i < M; ++i, ++k) r.h[Jet2<N>::index(map[i], map[j])] = a.h[k];
  return r;
}
template <int N, template <int> class J, int M>
V3<J<N>> lift(const V3<J<M>>& a, const std::type_identity_t<std::array<int, M>>& map) {
  return {{lift<N>(a[0], map), lift<N>(a[1], map), lift<N>(a[2], map)}};
}

// u . w for u depending on the first M of 2M variables and w on the last M, each given as an M-jet:
// the product rule with the Hessian's known block structure (no lifting, no zero blocks multiplied).
// Summed in locals and stored once: accumulating in the returned jet made every partial sum a
// store and a reload (stalled store forwarding). The same operations in the same order.
template <int M>
Jet1<2 * M> split_dot(const V3<Jet1<M>>& u, const V3<Jet1<M>>& w) {
  double v = 0.0, g[2 * M] = {};
  for (int k = 0; k < 3; ++k) {
    v += u[k].v * w[k].v;
    for (int i = 0; i < M; ++i) {
      g[i] += w[k].v * u[k].g[i];
      g[M + i] += u[k].v * w[k].g[i];
    }
  }
  Jet1<2 * M> r{NoInit{}};
  r.v = v;
  for (int i = 0; i < 2 * M; ++i) r.g[i] = g[i];
  return r;
}
template <int M>
Jet2<2 * M> split_dot(const V3<Jet2<M>>& u, const V3<Jet2<M>>& w) {
  using R = Jet2<2 * M>;
  // Every entry is written once, as its sum over the three components taken from 0.0 in component
  // order: the bits of accumulating into a zeroed jet (no fused multiply-adds, as this project
  // compiles), without the zeroing and without a store and a reload of every entry per component.
  // The three blocks cover all of the packed Hessian.
  const auto sum3 = [](double a, double b, double c) { return ((0.0 + a) + b) + c; };
  R r{NoInit{}};
  r.v = sum3(u[0].v * w[0].v, u[1].v * w[1].v, u[2].v * w[2].v);
  for (int i = 0; i < M; ++i) {
    r.g[i] = sum3(w[0].v * u[0].g[i], w[1].v * u[1].g[i], w[2].v * u[2].g[i]);
    r.g[M + i] = sum3(u[0].v * w[0].g[i], u[1].v * w[1].g[i], u[2].v * w[2].g[i]);
  }
  for (int j = 0, l = 0; j < M; ++j)
    for (int i = j; i < M; ++i, ++l) {
      r.h[R::index(i, j)] = sum3(w[0].v * u[0].h[l], w[1].v * u[1].h[l], w[2].v * u[2].h[l]);
      r.h[R::index(M + i, M + j)] = sum3(u[0].v * w[0].h[l], u[1].v * w[1].h[l], u[2].v * w[2].h[l]);
    }
  for (int j = 0; j < M; ++j)
    for (int i = 0; i < M; ++i)
      r.h[R::index(M + i, j)] = sum3(w[0].g[i] * u[0].g[j], w[1].g[i] * u[1].g[j], w[2].g[i] * u[2].g[j]);
  return r;
}

// u w for u depending on the first M of 2M variables and w on the last M (cf. split_dot).
template <int M>
Jet2<2 * M> split_mul(const Jet2<M>& u, const Jet2<M>& w) {
  using R = Jet2<2 * M>;
  R r{NoInit{}};
  r.v = u.v * w.v;
  r.g.template head<M>() = w.v * u.g;
  r.g.template tail<M>() = u.v * w.g;
  for (int j = 0, l = 0; j < M; ++j) {
    for (int i = j; i < M; ++i, ++l) {
      r.h[R::index(i, j)] = w.v * u.h[l];
      r.h[R::index(M + i, M + j)] = u.v * w.h[l];
    }
    for (int i = 0; i < M; ++i) r.h[R::index(M + i, j)] = w.g[i] * u.g[j];
  }
  return r;
}

}  // namespace iss::refrod::ad
