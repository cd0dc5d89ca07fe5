// The forward-mode jets of include/iss/jets.hpp: every operation's gradient and Hessian against
// central differences of the values, the three jet orders giving the same value bit for bit, and
// the structured products (lift, split_dot, split_mul) against the plain product in all variables.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>

#include "iss/jets.hpp"

using namespace iss::refrod::ad;

namespace {

// A function of three variables that uses every operation the jets define.
template <class J>
J mix(const J& a, const J& b, const J& c) {
  const J s = sqrt(a * a + b * b + 1.0);
  const J t = atan2(b - 0.3 * c, a + 2.0);
  return sin(a * c) / s + cos(t) * (2.0 - b) - inverse(c + 3.0) + (1.0 / (a + 4.0)) + t / s - (c * 0.5 + 1.0);
}

template <template <int> class J>
J<3> mix_at(const std::array<double, 3>& x) {
  return mix(seed<J, 3>(x[0], 0), seed<J, 3>(x[1], 1), seed<J, 3>(x[2], 2));
}

double mix_value(std::array<double, 3> x) { return mix(x[0] + Jet0<3>(0.0), x[1] + Jet0<3>(0.0), x[2] + Jet0<3>(0.0)).v; }

}  // namespace

TEST_CASE("jets: gradient and Hessian of every operation match central differences", "[jets]") {
  for (const std::array<double, 3> x : {std::array{0.3, -0.7, 1.1}, std::array{-1.2, 0.4, 0.05}, std::array{2.0, 1.5, -0.9}}) {
    const Jet1<3> j1 = mix_at<Jet1>(x);
    const Jet2<3> j2 = mix_at<Jet2>(x);
    const auto H = j2.hessian();
    const double h = 1e-5;
    for (int i = 0; i < 3; ++i) {
      auto xp = x, xm = x;
      xp[i] += h;
      xm[i] -= h;
      const double fd = (mix_value(xp) - mix_value(xm)) / (2 * h);
      CHECK(j1.g[i] == Approx(fd).epsilon(1e-8).margin(1e-9));
      CHECK(j2.g[i] == j1.g[i]);  // the same chain rule applied in the same order
      const Jet1<3> gp = mix_at<Jet1>(xp), gm = mix_at<Jet1>(xm);
      for (int k = 0; k < 3; ++k) CHECK(H(i, k) == Approx((gp.g[k] - gm.g[k]) / (2 * h)).epsilon(1e-7).margin(1e-8));
    }
    CHECK(H.isApprox(H.transpose()));
  }
}

TEST_CASE("jets: Jet0, Jet1 and Jet2 give the same value bit for bit", "[jets]") {
  const std::array<double, 3> x{0.71, -0.2, 0.43};
  const double v0 = mix_at<Jet0>(x).v;
  CHECK(mix_at<Jet1>(x).v == v0);
  CHECK(mix_at<Jet2>(x).v == v0);
}

TEST_CASE("jets: lift, split_dot and split_mul equal the product computed in all variables", "[jets]") {
  const double u0[3] = {0.3, -1.1, 0.8}, w0[3] = {1.4, 0.2, -0.5};
  // u depends on variables 0, 1 (as a 2-jet), w on variables 2, 3.
  auto make = [](const double* base, auto seed_a, auto seed_b) {
    using J = decltype(seed_a);
    return iss::refrod::V3<J>{{base[0] * seed_a + seed_b, sin(seed_a) * base[1], base[2] + seed_a * seed_b}};
  };
  const Jet2<2> a = seed<Jet2, 2>(0.6, 0), b = seed<Jet2, 2>(-0.4, 1);
  const Jet2<2> c = seed<Jet2, 2>(1.3, 0), d = seed<Jet2, 2>(0.25, 1);
  const auto u = make(u0, a, b), w = make(w0, c, d);
  const Jet2<4> A = seed<Jet2, 4>(0.6, 0), B = seed<Jet2, 4>(-0.4, 1), C = seed<Jet2, 4>(1.3, 2), D = seed<Jet2, 4>(0.25, 3);
  const auto U = make(u0, A, B), W = make(w0, C, D);
  const Jet2<4> full = U[0] * W[0] + U[1] * W[1] + U[2] * W[2];
  const Jet2<4> split = split_dot<2>(u, w);
  CHECK(split.v == Approx(full.v).epsilon(1e-15));
  for (int i = 0; i < 4; ++i) CHECK(split.g[i] == Approx(full.g[i]).epsilon(1e-14).margin(1e-15));
  for (int k = 0; k < Jet2<4>::P; ++k) CHECK(split.h[k] == Approx(full.h[k]).epsilon(1e-14).margin(1e-15));

  const Jet2<4> m_full = U[1] * W[2], m_split = split_mul<2>(u[1], w[2]);
  for (int k = 0; k < Jet2<4>::P; ++k) CHECK(m_split.h[k] == Approx(m_full.h[k]).epsilon(1e-14).margin(1e-15));

  // lift places a 2-jet's derivatives at variables {1, 3} of a 4-jet.
  const Jet2<4> lifted = lift<4, 2>(u[2], {1, 3});
  const auto H2 = u[2].hessian();
  const auto H4 = lifted.hessian();
  CHECK(lifted.g[0] == 0.0);
  CHECK(lifted.g[1] == u[2].g[0]);
  CHECK(lifted.g[3] == u[2].g[1]);
  CHECK(H4(3, 1) == H2(1, 0));
  CHECK(H4(3, 3) == H2(1, 1));
  CHECK(H4(2, 2) == 0.0);
}
