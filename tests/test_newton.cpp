// The `newton` back-end (solvers/newton_solver.cpp) on problems with known solutions and exact
// Hessians: Hock-Schittkowski 6, 7 and 39, quadratics on the unit sphere, a nonconvex double well, a
// redundant and a tangent constraint pair, and a hanging chain of 2 000 links checked against the
// exact discrete solution.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "case_study.hpp"
#include "iss/solvers/newton_solver.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stages.hpp"
#include "iss/verdict.hpp"
#include "source_tree.hpp"

using namespace iss;
using iss::test::scene_path;

namespace {

// A small problem with dense derivatives given as functions: Jacobian m x n row-major, Hessian of
// the Lagrangian n x n row-major (only its lower triangle is handed out).
class DenseProblem : public Problem {
 public:
  using Fn = std::function<double(const double*)>;
  using VecFn = std::function<void(const double*, double*)>;
  using HessFn = std::function<void(const double* x, double obj_factor, const double* lambda, double* H)>;

  DenseProblem(int n, int m, std::vector<double> x0, Fn f, VecFn grad, VecFn cons, VecFn jac, HessFn hess)
      : n_(n), m_(m), x0_(std::move(x0)), f_(std::move(f)), grad_(std::move(grad)), cons_(std::move(cons)),
        jac_(std::move(jac)), hess_(std::move(hess)) {
    lo_.assign(n, -std::numeric_limits<double>::infinity());
    hi_.assign(n, std::numeric_limits<double>::infinity());
    cl_.assign(m, 0.0);
    cu_.assign(m, 0.0);
    for (int k = 0; k < m; ++k)
      for (int j = 0; j < n; ++j) js_.push_back({k, j});
    for (int i = 0; i < n; ++i)
      for (int j = 0; j <= i; ++j) hs_.push_back({i, j});
  }

  int num_variables() const override { return n_; }
  int num_constraints() const override { return m_; }
  void start_point(std::span<double> x) const override { std::copy(x0_.begin(), x0_.end(), x.begin()); }
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override {
    std::copy(lo_.begin(), lo_.end(), lo.begin());
    std::copy(hi_.begin(), hi_.end(), hi.begin());
  }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    std::copy(cl_.begin(), cl_.end(), cl.begin());
    std::copy(cu_.begin(), cu_.end(), cu.begin());
  }
  double energy(std::span<const double> x) override { return f_(x.data()); }
  void gradient(std::span<const double> x, std::span<double> g) override { grad_(x.data(), g.data()); }
  void constraints(std::span<const double> x, std::span<double> c) override {
    if (m_ > 0) cons_(x.data(), c.data());
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    if (m_ > 0) jac_(x.data(), v.data());
  }
  bool has_hessian() const override { return with_hessian; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hs_; }
  void hessian_values(std::span<const double> x, double of, std::span<const double> l, std::span<double> v) override {
    std::vector<double> H(static_cast<size_t>(n_) * n_, 0.0);
    hess_(x.data(), of, l.data(), H.data());
    for (size_t e = 0; e < hs_.size(); ++e) v[e] = H[static_cast<size_t>(hs_[e].row) * n_ + hs_[e].col];
  }

  bool with_hessian = true;
  std::vector<double> lo_, hi_, cl_, cu_;

 private:
  int n_, m_;
  std::vector<double> x0_;
  Fn f_;
  VecFn grad_, cons_, jac_;
  HessFn hess_;
  std::vector<SparsityEntry> js_, hs_;
};

// Hock & Schittkowski problem 6: min (1 - x1)^2, 10 (x2 - x1^2) = 0; x* = (1, 1), f* = 0.
DenseProblem hs6() {
  return DenseProblem(
      2, 1, {-1.2, 1.0}, [](const double* x) { return (1 - x[0]) * (1 - x[0]); },
      [](const double* x, double* g) {
        g[0] = -2 * (1 - x[0]);
        g[1] = 0;
      },
      [](const double* x, double* c) { c[0] = 10 * (x[1] - x[0] * x[0]); },
      [](const double* x, double* J) {
        J[0] = -20 * x[0];
        J[1] = 10;
      },
      [](const double*, double of, const double* l, double* H) {
        H[0] = 2 * of - 20 * l[0];
        H[1] = H[2] = H[3] = 0;
      });
}

// HS 7: min log(1 + x1^2) - x2, (1 + x1^2)^2 + x2^2 - 4 = 0; x* = (0, sqrt 3), f* = -sqrt 3.
DenseProblem hs7() {
  return DenseProblem(
      2, 1, {2.0, 2.0}, [](const double* x) { return std::log(1 + x[0] * x[0]) - x[1]; },
      [](const double* x, double* g) {
        g[0] = 2 * x[0] / (1 + x[0] * x[0]);
        g[1] = -1;
      },
      [](const double* x, double* c) { c[0] = (1 + x[0] * x[0]) * (1 + x[0] * x[0]) + x[1] * x[1] - 4; },
      [](const double* x, double* J) {
        J[0] = 4 * x[0] * (1 + x[0] * x[0]);
        J[1] = 2 * x[1];
      },
      [](const double* x, double of, const double* l, double* H) {
        const double s = 1 + x[0] * x[0];
        H[0] = of * 2 * (1 - x[0] * x[0]) / (s * s) + l[0] * (4 + 12 * x[0] * x[0]);
        H[1] = H[2] = 0;
        H[3] = l[0] * 2;
      });
}

// HS 39: min -x1, x2 - x1^3 - x3^2 = 0, x1^2 - x2 - x4^2 = 0; x* = (1, 1, 0, 0), f* = -1.
DenseProblem hs39() {
  return DenseProblem(
      4, 2, {2, 2, 2, 2}, [](const double* x) { return -x[0]; },
      [](const double*, double* g) {
        g[0] = -1;
        g[1] = g[2] = g[3] = 0;
      },
      [](const double* x, double* c) {
        c[0] = x[1] - x[0] * x[0] * x[0] - x[2] * x[2];
        c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
      },
      [](const double* x, double* J) {
        const double J0[] = {-3 * x[0] * x[0], 1, -2 * x[2], 0, 2 * x[0], -1, 0, -2 * x[3]};
        std::copy(J0, J0 + 8, J);
      },
      [](const double* x, double, const double* l, double* H) {
        std::fill(H, H + 16, 0.0);
        H[0] = -6 * x[0] * l[0] + 2 * l[1];
        H[10] = -2 * l[0];
        H[15] = -2 * l[1];
      });
}

// Q = R diag(ev) R with the Householder reflection R = I - 2 v v^T / v^T v, v = (1, 2, 3, 4): its
// eigenvectors are the columns of R.
struct SphereQuadratic {
  double ev[4] = {3, -1, 2, 5};
  double R[16], Q[16];
  SphereQuadratic() {
    const double v[4] = {1, 2, 3, 4}, vv = 30;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) R[4 * i + j] = (i == j ? 1.0 : 0.0) - 2 * v[i] * v[j] / vv;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        Q[4 * i + j] = 0;
        for (int k = 0; k < 4; ++k) Q[4 * i + j] += R[4 * i + k] * ev[k] * R[4 * j + k];
      }
  }
  std::vector<double> eigenvector(int k) const { return {R[k], R[4 + k], R[8 + k], R[12 + k]}; }
};

// min x^T Q x on |x|^2 = 1 (written as c(x) = |x|^2 with cl = cu = 1), the constraint repeated
// `copies` times. The minimum is the smallest eigenvalue, -1.
DenseProblem sphere(const SphereQuadratic& S, std::vector<double> x0, int copies = 1) {
  const SphereQuadratic s = S;
  DenseProblem p(
      4, copies, std::move(x0),
      [s](const double* x) {
        double f = 0;
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j) f += x[i] * s.Q[4 * i + j] * x[j];
        return f;
      },
      [s](const double* x, double* g) {
        for (int i = 0; i < 4; ++i) {
          g[i] = 0;
          for (int j = 0; j < 4; ++j) g[i] += 2 * s.Q[4 * i + j] * x[j];
        }
      },
      [copies](const double* x, double* c) {
        for (int k = 0; k < copies; ++k) c[k] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
      },
      [copies](const double* x, double* J) {
        for (int k = 0; k < copies; ++k)
          for (int j = 0; j < 4; ++j) J[4 * k + j] = 2 * x[j];
      },
      [s, copies](const double*, double of, const double* l, double* H) {
        double lsum = 0;
        for (int k = 0; k < copies; ++k) lsum += l[k];
        for (int i = 0; i < 16; ++i) H[i] = 2 * of * s.Q[i] + (i % 5 == 0 ? 2 * lsum : 0.0);
      });
  p.cl_.assign(copies, 1.0);
  p.cu_.assign(copies, 1.0);
  return p;
}

std::vector<double> normalised(std::vector<double> v) {
  double s = 0;
  for (double a : v) s += a * a;
  for (double& a : v) a /= std::sqrt(s);
  return v;
}

const NewtonDetails& details(const SolverReport& r) {
  const auto* d = std::any_cast<NewtonDetails>(&r.details);
  REQUIRE(d != nullptr);
  return *d;
}

// Quadratic convergence: newton's stationarity measure M is a relative energy, quadratic in the
// residual, so s = sqrt(M) is linear in it. On the final approach (the iterates after the last one
// with M above 1e-2 or infinite: the wrong inertia; an infeasible start can also have a small one)
// s_{k+1} <= C s_k^2 for every pair, C = 1e3, unless s_{k+1} is already below 1e-5 (M below the
// default tolerance 1e-10, where the run stops whatever the rounding of its last step). At least one
// pair must have s_k <= 1e-2, where a linear rate slower than 0.1 already violates the bound.
void check_quadratic(const NewtonDetails& d) {
  const std::vector<double>& M = d.stationarity;
  constexpr double C = 1e3;
  INFO("stationarity: " << [&] {
    std::ostringstream s;
    for (double v : M) s << v << ' ';
    return s.str();
  }());
  REQUIRE(M.size() >= 3);
  REQUIRE(M.back() <= 1e-10);
  size_t from = 0;
  for (size_t k = 0; k < M.size(); ++k)
    if (!(M[k] <= 1e-2)) from = k + 1;
  int decisive = 0;
  for (size_t k = from; k + 1 < M.size(); ++k) {
    const double s0 = std::sqrt(M[k]), s1 = std::sqrt(M[k + 1]);
    CHECK(s1 <= std::max(C * s0 * s0, 1e-5));
    if (s0 <= 1e-2 && s1 <= C * s0 * s0) ++decisive;
  }
  CHECK(decisive >= 1);
}

// Hanging chain: N links of length L = 1 between fixed ends (0,0,0) and (D,0,0), a weight w = 1/N at
// every interior node (gravity along -z), so the chain weighs about 1 whatever N.
// (With unit weights the rounding of the O(N) coordinates alone leaves a stationarity residual of
// ~ N^2 eps, above 1e-10 for N = 2000: no solver could meet the tolerance.) Variables: the 3 (N - 1) interior coordinates. Constraints: one
// per link, |p_{k+1} - p_k|^2 - L^2 = 0. The energy is linear; the Hessian of the Lagrangian is
// sum_k lambda_k 2 [[I, -I], [-I, I]] over each link: banded.
class HangingChain : public Problem {
 public:
  HangingChain(int links, double length_ratio, double weight = -1)
      : N_(links), L_(1.0), D_(links / length_ratio), w_(weight > 0 ? weight : 1.0 / links) {
    const int n = 3 * (N_ - 1);
    for (int k = 0; k < N_; ++k)
      for (int a = 0; a < 3; ++a) {
        if (k >= 1) js_.push_back({k, var(k, a)});
        if (k + 1 <= N_ - 1) js_.push_back({k, var(k + 1, a)});
      }
    for (int i = 1; i <= N_ - 1; ++i)
      for (int a = 0; a < 3; ++a) {
        if (i >= 2) hs_.push_back({var(i, a), var(i - 1, a)});
        hs_.push_back({var(i, a), var(i, a)});
      }
    (void)n;
  }
  int num_variables() const override { return 3 * (N_ - 1); }
  int num_constraints() const override { return N_; }
  // A parabola in the xz-plane whose length is about N L, bulged sideways by 1 % of the span.
  void start_point(std::span<double> x) const override {
    const double h = D_ * std::sqrt(3.0 / 8.0 * (N_ * L_ / D_ - 1));
    for (int i = 1; i <= N_ - 1; ++i) {
      const double s = static_cast<double>(i) / N_;
      x[var(i, 0)] = D_ * s;
      x[var(i, 1)] = 0.01 * D_ * std::sin(M_PI * s);
      x[var(i, 2)] = -4 * h * s * (1 - s);
    }
  }
  double energy(std::span<const double> x) override {
    double f = 0;
    for (int i = 1; i <= N_ - 1; ++i) f += w_ * x[var(i, 2)];
    return f;
  }
  void gradient(std::span<const double>, std::span<double> g) override {
    for (int i = 1; i <= N_ - 1; ++i) {
      g[var(i, 0)] = 0;
      g[var(i, 1)] = 0;
      g[var(i, 2)] = w_;
    }
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    for (int k = 0; k < N_; ++k) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = node(x, k + 1, a) - node(x, k, a);
        d2 += d * d;
      }
      c[k] = d2 - L_ * L_;
    }
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    size_t e = 0;
    for (int k = 0; k < N_; ++k)
      for (int a = 0; a < 3; ++a) {
        const double d = node(x, k + 1, a) - node(x, k, a);
        if (k >= 1) v[e++] = -2 * d;
        if (k + 1 <= N_ - 1) v[e++] = 2 * d;
      }
  }
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hs_; }
  void hessian_values(std::span<const double>, double, std::span<const double> l, std::span<double> v) override {
    size_t e = 0;
    for (int i = 1; i <= N_ - 1; ++i)
      for (int a = 0; a < 3; ++a) {
        if (i >= 2) v[e++] = -2 * l[i - 1];
        v[e++] = 2 * (l[i - 1] + l[i]);
      }
  }

  // Node i's coordinate a, the fixed ends included.
  double node(std::span<const double> x, int i, int a) const {
    if (i == 0) return 0.0;
    if (i == N_) return a == 0 ? D_ : 0.0;
    return x[var(i, a)];
  }
  // The exact equilibrium: the horizontal tension T is constant, the vertical one drops by the weight
  // w at each node, so link k has slope -((N - 1)/2 - k) w / T; T makes the links span D.
  std::vector<double> exact_nodes_xz() const {
    auto span_of = [&](double T) {
      double s = 0;
      for (int k = 0; k < N_; ++k) {
        const double t = -((N_ - 1) / 2.0 - k) * w_ / T;
        s += L_ / std::sqrt(1 + t * t);
      }
      return s;
    };
    double lo = 1e-6, hi = 1e12;
    for (int it = 0; it < 300; ++it) {
      const double mid = std::sqrt(lo * hi);
      (span_of(mid) < D_ ? lo : hi) = mid;
    }
    const double T = std::sqrt(lo * hi);
    std::vector<double> p(2 * (N_ + 1), 0.0);
    for (int k = 0; k < N_; ++k) {
      const double t = -((N_ - 1) / 2.0 - k) * w_ / T, q = L_ / std::sqrt(1 + t * t);
      p[2 * (k + 1)] = p[2 * k] + q;
      p[2 * (k + 1) + 1] = p[2 * k + 1] + q * t;
    }
    return p;
  }
  int links() const { return N_; }
  double span() const { return D_; }

 private:
  int var(int i, int a) const { return 3 * (i - 1) + a; }
  int N_;
  double L_, D_, w_;
  std::vector<SparsityEntry> js_, hs_;
};

double max_abs_constraint(Problem& p, const std::vector<double>& x) {
  std::vector<double> c(p.num_constraints()), cl(c.size()), cu(c.size());
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  double v = 0;
  for (size_t k = 0; k < c.size(); ++k) v = std::max(v, std::abs(c[k] - cl[k]));
  return v;
}

}  // namespace

TEST_CASE("newton solves HS6, HS7 and HS39 to their known optima", "[newton]") {
  // The stationarity measure is quadratic in the distance to the solution (a relative energy), so
  // x to 1e-10 asks for a measure far below the default 1e-10: 1e-15, just above its rounding floor
  // (the violation's price, ~eps relative), and a violation of 1e-12.
  SolverOptions o;
  o.tolerance = 1e-15;
  o.constraint_tolerance = 1e-12;
  SECTION("HS6") {
    auto p = hs6();
    const auto r = solve_with_newton(p, o, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(std::abs(r.x[0] - 1) <= 1e-10);
    CHECK(std::abs(r.x[1] - 1) <= 1e-10);
    CHECK(std::abs(p.energy(r.x)) <= 1e-10);
    // No quadratic-rate check here: the last step lands on the solution from a residual of ~0.3.
  }
  SECTION("HS7") {
    auto p = hs7();
    const auto r = solve_with_newton(p, o, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(std::abs(r.x[0]) <= 1e-10);
    CHECK(std::abs(r.x[1] - std::sqrt(3.0)) <= 1e-10);
    CHECK(std::abs(p.energy(r.x) + std::sqrt(3.0)) <= 1e-10);
    check_quadratic(details(r));
  }
  SECTION("HS39") {
    auto p = hs39();
    const auto r = solve_with_newton(p, o, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    const double xs[] = {1, 1, 0, 0};
    for (int i = 0; i < 4; ++i) CHECK(std::abs(r.x[i] - xs[i]) <= 1e-10);
    CHECK(std::abs(p.energy(r.x) + 1) <= 1e-10);
    check_quadratic(details(r));
  }
}

TEST_CASE("newton finds the smallest eigenvalue of a quadratic on the unit sphere", "[newton]") {
  const SphereQuadratic S;
  auto p = sphere(S, normalised({1, 0.5, -0.3, 0.2}));
  SolverOptions o;
  o.tolerance = 1e-15;  // see the HS tests
  o.constraint_tolerance = 1e-12;
  const auto r = solve_with_newton(p, o, {});
  INFO(r.message);
  REQUIRE(r.exit == SolverExit::Success);
  CHECK(std::abs(p.energy(r.x) - (-1.0)) <= 1e-10);
  const auto v = S.eigenvector(1);
  const double sign = (r.x[0] * v[0] + r.x[1] * v[1] + r.x[2] * v[2] + r.x[3] * v[3]) > 0 ? 1.0 : -1.0;
  for (int i = 0; i < 4; ++i) CHECK(std::abs(r.x[i] - sign * v[i]) <= 1e-10);
  CHECK(max_abs_constraint(p, r.x) <= 1e-10);
  check_quadratic(details(r));
}

TEST_CASE("newton corrects the inertia where the Hessian is indefinite and ends at a minimum", "[newton]") {
  SECTION("sphere, started next to the largest eigenvector (a local maximum)") {
    const SphereQuadratic S;
    auto x0 = S.eigenvector(3);
    const auto w = S.eigenvector(0);
    for (int i = 0; i < 4; ++i) x0[i] += 0.05 * w[i];
    auto p = sphere(S, normalised(x0));
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(details(r).inertia_corrections >= 1);
    // The only local minimum on the sphere is the smallest eigenvector: the other eigenvectors are
    // saddles or the maximum, KKT points too, where plain Newton would happily stop.
    CHECK(std::abs(p.energy(r.x) - (-1.0)) <= 1e-10);
  }
  SECTION("double well along a line") {
    // min x^4/4 - x^2 + y^2 subject to y = x/2: along the line f = x^4/4 - 3x^2/4, a maximum at 0 and
    // minima at x = +-sqrt(3/2), f = -9/16. Plain Newton from x = 0.1 goes to the maximum.
    DenseProblem p(
        2, 1, {0.1, 0.05}, [](const double* x) { return std::pow(x[0], 4) / 4 - x[0] * x[0] + x[1] * x[1]; },
        [](const double* x, double* g) {
          g[0] = std::pow(x[0], 3) - 2 * x[0];
          g[1] = 2 * x[1];
        },
        [](const double* x, double* c) { c[0] = x[1] - 0.5 * x[0]; },
        [](const double*, double* J) {
          J[0] = -0.5;
          J[1] = 1;
        },
        [](const double* x, double of, const double*, double* H) {
          H[0] = of * (3 * x[0] * x[0] - 2);
          H[1] = H[2] = 0;
          H[3] = 2 * of;
        });
    SolverOptions o;
    o.tolerance = 1e-15;  // x to 1e-10: see the HS tests
    const auto r = solve_with_newton(p, o, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(details(r).inertia_corrections >= 1);
    CHECK(std::abs(std::abs(r.x[0]) - std::sqrt(1.5)) <= 1e-10);
    CHECK(std::abs(r.x[1] - 0.5 * r.x[0]) <= 1e-10);
    CHECK(std::abs(p.energy(r.x) + 9.0 / 16.0) <= 1e-10);
    // Second-order check: the reduced Hessian along the line, 3 x^2 - 3/2, is positive.
    CHECK(3 * r.x[0] * r.x[0] - 1.5 > 1);
  }
}

TEST_CASE("newton converges with a rank-deficient Jacobian", "[newton]") {
  SECTION("the sphere constraint written twice") {
    const SphereQuadratic S;
    auto p = sphere(S, normalised({1, 0.5, -0.3, 0.2}), 2);
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(std::abs(p.energy(r.x) - (-1.0)) <= 1e-10);
    CHECK(max_abs_constraint(p, r.x) <= 1e-10);
  }
  SECTION("two circles tangent at the solution") {
    // x^2 + (y - 1)^2 = 1 and x^2 + (y + 1)^2 = 1 meet only on the line x = y = 0, where their
    // gradients are parallel. min x^2 + (y - 1/2)^2 + (z - 1)^2: the solution is (0, 0, 1), f = 1/4,
    // multipliers (-3/4, -1/4). Feasibility is quadratic in x there: |c| <= 1e-10 means |x| ~ 1e-5.
    DenseProblem p(
        3, 2, {0.3, 0.2, 0.0},
        [](const double* x) { return x[0] * x[0] + (x[1] - 0.5) * (x[1] - 0.5) + (x[2] - 1) * (x[2] - 1); },
        [](const double* x, double* g) {
          g[0] = 2 * x[0];
          g[1] = 2 * (x[1] - 0.5);
          g[2] = 2 * (x[2] - 1);
        },
        [](const double* x, double* c) {
          c[0] = x[0] * x[0] + (x[1] - 1) * (x[1] - 1) - 1;
          c[1] = x[0] * x[0] + (x[1] + 1) * (x[1] + 1) - 1;
        },
        [](const double* x, double* J) {
          const double J0[] = {2 * x[0], 2 * (x[1] - 1), 0, 2 * x[0], 2 * (x[1] + 1), 0};
          std::copy(J0, J0 + 6, J);
        },
        [](const double*, double of, const double* l, double* H) {
          std::fill(H, H + 9, 0.0);
          H[0] = 2 * of + 2 * l[0] + 2 * l[1];
          H[4] = 2 * of + 2 * l[0] + 2 * l[1];
          H[8] = 2 * of;
        });
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    INFO(r.message);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(max_abs_constraint(p, r.x) <= 1e-10);
    CHECK(std::abs(r.x[0]) <= 1e-5);
    CHECK(std::abs(r.x[1]) <= 1e-10);
    CHECK(std::abs(r.x[2] - 1) <= 1e-10);
    CHECK(std::abs(p.energy(r.x) - 0.25) <= 1e-9);
  }
}

TEST_CASE("newton solves hanging chains of 2 000 and 20 000 links in a few quadratically convergent steps",
          "[newton]") {
  const int links = GENERATE(2000, 20000);
  HangingChain chain(links, 1.2);
  const auto r = solve_with_newton(chain, SolverOptions{}, {});
  INFO(r.message);
  REQUIRE(r.exit == SolverExit::Success);
  CHECK(r.iterations <= 25);
  CHECK(max_abs_constraint(chain, r.x) <= 1e-10);
  check_quadratic(details(r));
  // Against the exact equilibrium, node by node (coordinates are O(N)).
  const auto exact = chain.exact_nodes_xz();
  double err = 0;
  for (int i = 1; i < chain.links(); ++i) {
    err = std::max(err, std::abs(chain.node(r.x, i, 0) - exact[2 * i]));
    err = std::max(err, std::abs(chain.node(r.x, i, 1)));
    err = std::max(err, std::abs(chain.node(r.x, i, 2) - exact[2 * i + 1]));
  }
  INFO("largest node error " << err << " for a span of " << chain.span());
  CHECK(err <= 1e-9 * chain.span());
}

TEST_CASE("newton converges where the relative KKT residual has a rounding floor above its tolerance", "[newton]") {
  // Unit weights: the coordinates are O(1e3) and the Hessian O(1e3), so rounding x alone leaves a
  // relative KKT residual of ~5e-10 > 1e-10. The stationarity measure newton stops on (the relative
  // energy-norm Newton step) has no such floor: it must converge, and at second order.
  HangingChain chain(2000, 1.2, 1.0);
  const auto r = solve_with_newton(chain, SolverOptions{}, {});
  INFO(r.message);
  REQUIRE(r.exit == SolverExit::Success);
  CHECK(max_abs_constraint(chain, r.x) <= 1e-10);
  check_quadratic(details(r));
  CHECK(details(r).kkt_residuals.back() > 1e-10);  // the old measure could not have certified it
}

// Stage I of the case study's strand 2 (B1 / e-bar^3 ~ 1e7 .. 1e9): with 80 and 160 edges the relative
// KKT residual cannot get below ~1e-8 .. 1e-7 in double precision. The stationarity measure can:
// newton converges at second order, without a failed line search.
TEST_CASE("newton converges at second order on stiff rod stages", "[newton]") {
  const int edges = GENERATE(80, 160);
  const Scene sc = iss::test::case_study_scene("1>2>3", Vec3(0.10, 0.05, 2.00), edges);
  const int s = 1;
  std::vector<std::vector<double>> q;
  for (const auto& st : sc.strands) q.push_back(elastica_start(st, make_rod(st)));
  const StageProblem bishop = make_stage(StageKind::Elastica, sc, {s}, q, {q[s]});
  ReferenceStageProblem p(bishop);
  std::vector<IterationRecord> seen;
  const auto r = solve_with_newton(p, SolverOptions{}, [&](const IterationRecord& rec) { seen.push_back(rec); });
  INFO(r.message);
  REQUIRE(r.exit == SolverExit::Success);
  REQUIRE(!seen.empty());
  for (const auto& rec : seen) CHECK(std::isfinite(rec.kkt_residual));
  CHECK(max_abs_constraint(p, r.x) <= 1e-10);
  check_quadratic(details(r));
}

// The case study's three stages through newton alone, in code (stage I and II per strand, stage III
// on the three strands tied at the crossing). From the stage II result the overlap equations start
// ~0.6 .. 0.9 m infeasible and the multipliers pass through ~1e4 on the way: an l1 penalty that only
// ever grows then stays ~100x above what the multipliers need, and the line search crawls along the
// constraints with steps of 1e-2 (hundreds of iterations for the orders 2>1>3 and 2>3>1).
TEST_CASE("newton solves the case study's interlaced stage without crawling", "[newton]") {
  const std::string order = GENERATE(std::string("1>2>3"), std::string("2>1>3"), std::string("2>3>1"));
  INFO("order " << order);
  const Scene sc = iss::test::case_study_scene(order);
  std::vector<std::vector<double>> q;
  for (const auto& st : sc.strands) q.push_back(elastica_start(st, make_rod(st)));
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted}) {
    const auto fixed = q;
    for (int s = 0; s < 3; ++s) {
      const auto start = k == StageKind::Twisted ? twisted_start(sc.strands[s], make_rod(sc.strands[s]), q[s]) : q[s];
      StageProblem bp = make_stage(k, sc, {s}, {fixed[s]}, {start});
      ReferenceStageProblem rp(bp);
      const auto r = solve_with_newton(rp, SolverOptions{}, {});
      INFO(r.message);
      q[s] = rp.bishop_full_point(r.x);
      // Stages I and II solved by the workbench's verdict, recomputed at the returned geometry.
      StageProblem at = make_stage(k, sc, {s}, {fixed[s]}, {q[s]});
      ReferenceStageProblem measured(at);
      std::vector<double> xm(measured.num_variables());
      measured.start_point(xm);
      REQUIRE(assess_point(at, at.reduced_point(q[s]), {}, &measured, xm).converged());
    }
  }
  const auto ov = select_overlaps(sc, q);
  const StageProblem bp = make_stage(StageKind::Interlaced, sc, {0, 1, 2}, q, q, ov, OverlapForm::Vector);
  ReferenceStageProblem rp(bp);
  const auto r = solve_with_newton(rp, SolverOptions{}, {});
  INFO(r.message);
  CHECK(r.exit == SolverExit::Success);
  // The crawl this guards against took hundreds of iterations; Newton's method with a working
  // globalisation takes tens here, and converges at second order at the end.
  CHECK(r.iterations <= 60);
  check_quadratic(details(r));
  CHECK(max_abs_constraint(rp, r.x) <= 1e-10);
}

// The seven case-study scenes through the pipeline, as `iss solve --solver newton` runs them: every
// stage converged by the workbench's verdict, and no subproblem (a strand of stages I and II, the
// component of stage III) takes more than 60 iterations: the crawl of an l1 merit whose penalty stays
// far above the multipliers takes hundreds, Newton's method tens (docs/newton.md).
TEST_CASE("newton converges on the seven case-study scenes without crawling", "[newton]") {
  const char* files[] = {"case-study-order-1-3-2", "case-study-order-2-1-3", "case-study-order-2-3-1",
                         "case-study-order-3-1-2", "case-study-order-3-2-1", "case-study-v1", "case-study-v2"};
  const SolverInfo* newton = find_solver("newton");
  REQUIRE(newton != nullptr);
  for (const char* file : files) {
    const Scene sc = read_scene_file(scene_path(file));
    PipelineOptions po;
    po.frame = Frame::Reference;
    const auto r = run_pipeline(sc, newton->name, newton->solve, po);
    REQUIRE(r.stages.size() == 3);
    for (int k = 0; k < 3; ++k) {
      const auto& st = r.stages[k];
      INFO(file << " " << to_string(st.kind) << ": " << st.iterations << " iterations; " << st.solver_message);
      CHECK(st.status == StageStatus::Converged);
      CHECK(st.largest_subproblem_iterations <= 60);
      // The largest subproblem: between the mean and the sum, the whole count for one subproblem; each
      // strand of stages I and II within the 20.
      CHECK(st.largest_subproblem_iterations <= st.iterations);
      CHECK(st.largest_subproblem_iterations * st.subproblems >= st.iterations);
      if (st.subproblems == 1) CHECK(st.largest_subproblem_iterations == st.iterations);
    }
  }
}

TEST_CASE("newton stops at the iteration and time limits", "[newton]") {
  auto p = hs6();
  SolverOptions o;
  SECTION("max_iterations = 1") {
    o.max_iterations = 1;
    std::vector<IterationRecord> seen;
    const auto r = solve_with_newton(p, o, [&](const IterationRecord& rec) { seen.push_back(rec); });
    INFO(r.message);
    CHECK(r.exit == SolverExit::IterationLimit);
    CHECK(r.iterations == 1);
    REQUIRE(seen.size() == 2);
    CHECK(seen[0].iteration == 0);
    CHECK(seen[1].iteration == 1);
    CHECK(seen[0].energy == Approx(p.energy(std::vector<double>{-1.2, 1.0})));
    CHECK(r.history.size() == 2);
    CHECK(r.x.size() == 2);
    CHECK(r.x[0] != -1.2);  // one step was taken
  }
  SECTION("time_limit_s = 0") {
    o.time_limit_s = 0;
    const auto r = solve_with_newton(p, o, {});
    CHECK(r.exit == SolverExit::TimeLimit);
    CHECK(r.iterations == 0);
  }
}

TEST_CASE("newton reports every iteration to the observer and in the history", "[newton]") {
  auto p = hs7();
  std::vector<IterationRecord> seen;
  const auto r = solve_with_newton(p, SolverOptions{}, [&](const IterationRecord& rec) { seen.push_back(rec); });
  REQUIRE(r.exit == SolverExit::Success);
  REQUIRE(seen.size() == static_cast<size_t>(r.iterations) + 1);
  REQUIRE(r.history.size() == seen.size());
  for (size_t k = 0; k < seen.size(); ++k) {
    CHECK(seen[k].iteration == static_cast<int>(k));
    CHECK(r.history[k].energy == seen[k].energy);
    if (k > 0) CHECK(seen[k].time_s >= seen[k - 1].time_s);
  }
  CHECK(seen[0].max_violation == Approx(std::abs(25.0 + 4.0 - 4.0)));  // c(2, 2) = 25 + 4 - 4
  CHECK(seen.back().max_violation <= 1e-10);
  CHECK(details(r).stationarity.size() == seen.size());
  CHECK(details(r).kkt_residuals.size() == seen.size());
  CHECK(r.wall_time_s > 0);
}

TEST_CASE("newton reports divergence on an unbounded problem", "[newton]") {
  // min x without constraints: the Hessian is zero, every step is a shifted gradient step that grows.
  DenseProblem p(
      1, 0, {0.0}, [](const double* x) { return x[0]; }, [](const double*, double* g) { g[0] = 1; },
      [](const double*, double*) {}, [](const double*, double*) {},
      [](const double*, double, const double*, double* H) { H[0] = 0; });
  const auto r = solve_with_newton(p, SolverOptions{}, {});
  INFO(r.message);
  CHECK(r.exit == SolverExit::Diverged);
}

TEST_CASE("newton fails with a reason when the line search cannot decrease the merit", "[newton]") {
  // f = x^2 with the gradient's sign flipped: every Newton step goes uphill, whatever the shift.
  DenseProblem p(
      1, 0, {1.0}, [](const double* x) { return x[0] * x[0]; }, [](const double* x, double* g) { g[0] = -2 * x[0]; },
      [](const double*, double*) {}, [](const double*, double*) {},
      [](const double*, double of, const double*, double* H) { H[0] = 2 * of; });
  const auto r = solve_with_newton(p, SolverOptions{}, {});
  INFO(r.message);
  CHECK(r.exit == SolverExit::Failure);
  CHECK(r.message.find("line search failed") != std::string::npos);
  CHECK(r.iterations == 0);
  CHECK(r.x[0] == 1.0);
}

TEST_CASE("newton reports divergence on a non-finite start", "[newton]") {
  DenseProblem p(
      1, 0, {-1.0}, [](const double* x) { return std::log(x[0]); }, [](const double* x, double* g) { g[0] = 1 / x[0]; },
      [](const double*, double*) {}, [](const double*, double*) {},
      [](const double* x, double of, const double*, double* H) { H[0] = -of / (x[0] * x[0]); });
  const auto r = solve_with_newton(p, SolverOptions{}, {});
  INFO(r.message);
  CHECK(r.exit == SolverExit::Diverged);
  CHECK(r.message.find("start point") != std::string::npos);
}

TEST_CASE("newton refuses problems and options it cannot handle", "[newton]") {
  SECTION("no Hessian") {
    auto p = hs6();
    p.with_hessian = false;
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find("Hessian") != std::string::npos);
  }
  SECTION("an inequality row") {
    auto p = hs6();
    p.cl_[0] = -std::numeric_limits<double>::infinity();
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find("inequality") != std::string::npos);
  }
  SECTION("a finite variable bound") {
    auto p = hs6();
    p.lo_[1] = 0.0;
    const auto r = solve_with_newton(p, SolverOptions{}, {});
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find("bound") != std::string::npos);
  }
  SECTION("an unknown or malformed option, named") {
    for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
             {"no_such_option", "1"}, {"newton_factorisation", "cholesky"}, {"newton_delta_c", "0"}, {"newton_scaling", "x"}}) {
      auto p = hs6();
      SolverOptions o;
      o.extra[key] = value;
      const auto r = solve_with_newton(p, o, {});
      INFO(key << " = " << value << ": " << r.message);
      CHECK(r.exit == SolverExit::Refused);
      CHECK(r.message.find(key) != std::string::npos);
      CHECK(r.iterations == 0);
    }
  }
  SECTION("either factorisation, by name") {
    for (const char* form : {"automatic", "simplicial", "supernodal"}) {
      auto p = hs6();
      SolverOptions o;
      o.extra["newton_factorisation"] = form;
      const auto r = solve_with_newton(p, o, {});
      INFO(form << ": " << r.message);
      CHECK(r.exit == SolverExit::Success);
    }
  }
}

TEST_CASE("newton is in the registry as a Hessian-based back-end", "[newton]") {
  const SolverInfo* s = find_solver("newton");
  REQUIRE(s != nullptr);
  CHECK(s->needs_hessian);
  CHECK_FALSE(s->needs_energy_residuals);
  auto p = hs39();
  CountingProblem counted(p);
  const auto r = s->solve(counted, SolverOptions{}, {});
  CHECK(r.exit == SolverExit::Success);
  // One Hessian per iterate, the last one included: the stopping test factorises at the final point.
  CHECK(counted.counts().hessian == r.iterations + 1);
}
