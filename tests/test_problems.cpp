// The shared test problems (problems.hpp) are what they say: derivatives against central
// differences, and the stated optima feasible and stationary (KKT with least-squares multipliers).
#include <catch2/catch.hpp>

#include <cmath>
#include <initializer_list>
#include <numeric>
#include <span>
#include <vector>

#include "fd.hpp"
#include "problems.hpp"

using namespace iss;
using namespace iss::test;
using std::span;

namespace {

// Checks gradient, Jacobian and Hessian of the Lagrangian of a test problem against central differences.
void check_derivatives(Problem& p, const std::vector<double>& x, const std::vector<double>& lambda) {
  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> g(n);
  p.gradient(x, g);
  CHECK(fd_relative_error([&](span<const double> y, span<double> out) { out[0] = p.energy(y); }, x, 1, g) <
        1e-7);
  if (m > 0)
    CHECK(fd_relative_error([&](span<const double> y, span<double> out) { p.constraints(y, out); }, x, m,
                                       dense_jacobian(p, x)) < 1e-7);
  if (p.has_hessian()) {
    const double of = 0.7;
    auto grad_lagrangian = [&](span<const double> y, span<double> out) {
      std::vector<double> yv(y.begin(), y.end()), gy(n);
      p.gradient(yv, gy);
      const auto J = dense_jacobian(p, yv);
      for (int i = 0; i < n; ++i) {
        out[i] = of * gy[i];
        for (int k = 0; k < m; ++k) out[i] += lambda[k] * J[static_cast<size_t>(k) * n + i];
      }
    };
    CHECK(fd_relative_error(grad_lagrangian, x, n, dense_hessian(p, x, of, lambda)) < 1e-7);
  }
}

// Residual form: f = 1/2 |r|^2 and its Jacobian against central differences.
void check_residuals(Problem& p, const std::vector<double>& x) {
  const int n = p.num_variables(), me = p.num_energy_residuals();
  REQUIRE(me > 0);
  std::vector<double> r(me);
  p.energy_residuals(x, r);
  double half = 0;
  for (double ri : r) half += 0.5 * ri * ri;
  CHECK(half == Approx(p.energy(x)).epsilon(1e-14));
  const auto& s = p.energy_residual_jacobian_structure();
  std::vector<double> v(s.size()), J(static_cast<size_t>(me) * n, 0.0);
  p.energy_residual_jacobian_values(x, v);
  for (size_t k = 0; k < s.size(); ++k) J[static_cast<size_t>(s[k].row) * n + s[k].col] += v[k];
  const auto residuals = [&](span<const double> y, span<double> out) { p.energy_residuals(y, out); };
  CHECK(fd_relative_error(residuals, x, me, J) < 1e-7);
}

// Solves the k x k system M y = b in place (Gaussian elimination with partial pivoting; k <= 3 here).
std::vector<double> solve_small(std::vector<double> M, std::vector<double> b) {
  const int k = static_cast<int>(b.size());
  for (int c = 0; c < k; ++c) {
    int p = c;
    for (int r = c + 1; r < k; ++r)
      if (std::abs(M[r * k + c]) > std::abs(M[p * k + c])) p = r;
    for (int q = 0; q < k; ++q) std::swap(M[c * k + q], M[p * k + q]);
    std::swap(b[c], b[p]);
    for (int r = c + 1; r < k; ++r) {
      const double f = M[r * k + c] / M[c * k + c];
      for (int q = c; q < k; ++q) M[r * k + q] -= f * M[c * k + q];
      b[r] -= f * b[c];
    }
  }
  std::vector<double> y(k);
  for (int r = k - 1; r >= 0; --r) {
    double v = b[r];
    for (int q = r + 1; q < k; ++q) v -= M[r * k + q] * y[q];
    y[r] = v / M[r * k + r];
  }
  return y;
}

// At x*: feasible to `tol`, and g + A lambda = 0 (to `tol` relative to |g|) for the least-squares
// multipliers (normal equations) of the active rows and active variable bounds, the columns of A.
void check_kkt(Problem& p, const std::vector<double>& x, const std::vector<int>& active_rows,
               const std::vector<int>& active_bounds = {}, double tol = 1e-12) {
  const int n = p.num_variables();
  CHECK(constraint_violation(p, x) <= tol);
  std::vector<double> g(n);
  p.gradient(x, g);
  const auto J = dense_jacobian(p, x);
  std::vector<std::vector<double>> A;  // columns
  for (int r : active_rows) A.emplace_back(J.begin() + static_cast<long>(r) * n, J.begin() + (r + 1L) * n);
  for (int b : active_bounds) {
    A.emplace_back(n, 0.0);
    A.back()[b] = 1.0;
  }
  const int k = static_cast<int>(A.size());
  std::vector<double> AtA(static_cast<size_t>(k) * k), Atg(k);
  for (int a = 0; a < k; ++a) {
    for (int b = 0; b < k; ++b) AtA[a * k + b] = std::inner_product(A[a].begin(), A[a].end(), A[b].begin(), 0.0);
    Atg[a] = -std::inner_product(A[a].begin(), A[a].end(), g.begin(), 0.0);
  }
  const std::vector<double> lambda = solve_small(AtA, Atg);
  double residual = 0, gnorm = 0;
  for (int i = 0; i < n; ++i) {
    double r = g[i];
    for (int a = 0; a < k; ++a) r += A[a][i] * lambda[a];
    residual = std::max(residual, std::abs(r));
    gnorm = std::max(gnorm, std::abs(g[i]));
  }
  CHECK(residual <= tol * std::max(1.0, gnorm));
}

}  // namespace

TEST_CASE("test problems: derivatives against central differences", "[problems]") {
  HS6 hs6;
  HS7 hs7;
  HS39 hs39;
  HS71 hs71;
  LinearOnSphere sphere({1.0, -2.0, 3.0, 0.5, -1.0}, {-0.5, 0.5, -0.5, 0.0, 0.5});
  InconsistentPair inc({0.3, -0.4});
  check_derivatives(hs6, {-0.7, 1.3}, {0.9});
  check_derivatives(hs7, {0.6, 1.4}, {-0.3});
  check_derivatives(hs39, {1.3, 0.7, -0.4, 0.6}, {-0.8, 1.7});
  check_derivatives(hs71, {1.2, 4.1, 3.3, 1.9}, {0.6, -1.1});
  check_derivatives(sphere, {0.3, -0.2, 0.9, 0.1, 0.4}, {1.3});
  check_derivatives(inc, {0.3, -0.4}, {0.5, -0.2});
  check_residuals(hs6, {-0.7, 1.3});
  SphereProjection::Variant split;
  split.split_entry = true;
  SphereProjection projection({0.9, -0.5, 0.7, 0.3}, {0.5, 0.5, 0.5, 0.5}, split);
  CirclePairs circles({1.3, 0.4, -0.2, 0.9}, {1, 0, 0, 1});
  SpherePlane plane({0.8, -0.3, 0.6, 0.1}, {0.2, 0.2, 0.2, 0.2}, 0.5);
  for (DistanceEnergy* p : std::initializer_list<DistanceEnergy*>{&projection, &circles, &plane}) {
    check_derivatives(*p, {0.3, -0.6, 0.2, 0.7}, {1.1, -0.4});
    check_residuals(*p, {0.3, -0.6, 0.2, 0.7});
  }
  LinearOnCircle lc;
  check_derivatives(lc, {0.4, -1.1}, {0.7});
}

TEST_CASE("test problems: the stated optima are feasible and stationary", "[problems]") {
  HS6 hs6;
  HS7 hs7;
  HS39 hs39;
  HS71 hs71;
  LinearOnSphere sphere({1.0, -2.0, 2.0}, {0.5, 0.5, 0.5});
  CHECK(sphere.f_star == -3.0);
  check_kkt(hs6, hs6.x_star, {0});
  check_kkt(hs7, hs7.x_star, {0}, {}, 1e-15);
  check_kkt(hs39, hs39.x_star, {0, 1});
  check_kkt(sphere, sphere.x_star, {0}, {}, 1e-15);
  CHECK(hs6.energy(hs6.x_star) == hs6.f_star);
  CHECK(hs7.energy(hs7.x_star) == Approx(hs7.f_star).epsilon(1e-15));
  CHECK(hs39.energy(hs39.x_star) == hs39.f_star);
  // HS71 to its eight published digits: both rows and the lower bound of x1 active.
  CHECK(hs71.energy(hs71.x_star) == Approx(hs71.f_star).epsilon(1e-8));
  check_kkt(hs71, hs71.x_star, {0, 1}, {0}, 1e-6);
  SphereProjection projection({0.9, -0.5, 0.7, 0.3, -0.4}, {0.5, 0.5, 0.5, 0.5, 0.5}, {});
  CirclePairs circles({1.3, 0.4, -0.2, 0.9}, {1, 0, 0, 1});
  SpherePlane plane({0.8, -0.3, 0.6, 0.1}, {0.2, 0.2, 0.2, 0.2}, 0.5);
  check_kkt(projection, projection.optimum(), {0}, {}, 1e-15);
  check_kkt(circles, circles.optimum(), {0, 1}, {}, 1e-15);
  check_kkt(plane, plane.optimum(), {0, 1}, {}, 1e-14);
  LinearOnCircle lc;
  check_kkt(lc, {-1.0, -1.0}, {0}, {}, 1e-15);
}
