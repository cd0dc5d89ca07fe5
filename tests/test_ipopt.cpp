// The Ipopt back-end on small problems with known answers, in both Hessian modes, and on the ways
// a solve can end: iteration limit, wall-clock limit, infeasibility, bad options, a throwing problem.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "fd.hpp"
#include "iss/solvers/ipopt_solver.hpp"
#include "iss/problem.hpp"

namespace {

using iss::Problem;
using iss::SolverExit;
using iss::SolverOptions;
using iss::SolverReport;
using iss::SparsityEntry;
using std::span;

// Dense helpers for the derivative self-checks of the test problems below.
std::vector<double> dense_jacobian(Problem& p, const std::vector<double>& x) {
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& s = p.jacobian_structure();
  std::vector<double> v(s.size()), J(static_cast<size_t>(m) * n, 0.0);
  p.jacobian_values(x, v);
  for (size_t k = 0; k < s.size(); ++k) J[static_cast<size_t>(s[k].row) * n + s[k].col] += v[k];
  return J;
}

// Full symmetric Hessian of the Lagrangian, from the lower-triangle triplets.
std::vector<double> dense_hessian(Problem& p, const std::vector<double>& x, double of, const std::vector<double>& l) {
  const int n = p.num_variables();
  const auto& s = p.hessian_structure();
  std::vector<double> v(s.size()), H(static_cast<size_t>(n) * n, 0.0);
  p.hessian_values(x, of, l, v);
  for (size_t k = 0; k < s.size(); ++k) {
    H[static_cast<size_t>(s[k].row) * n + s[k].col] += v[k];
    if (s[k].row != s[k].col) H[static_cast<size_t>(s[k].col) * n + s[k].row] += v[k];
  }
  return H;
}

// Checks gradient, Jacobian and Hessian of the Lagrangian of a test problem against central differences.
void check_derivatives(Problem& p, const std::vector<double>& x, const std::vector<double>& lambda) {
  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> g(n);
  p.gradient(x, g);
  CHECK(iss::test::fd_relative_error([&](span<const double> y, span<double> out) { out[0] = p.energy(y); }, x, 1, g) <
        1e-7);
  if (m > 0)
    CHECK(iss::test::fd_relative_error([&](span<const double> y, span<double> out) { p.constraints(y, out); }, x, m,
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
    CHECK(iss::test::fd_relative_error(grad_lagrangian, x, n, dense_hessian(p, x, of, lambda)) < 1e-7);
  }
}

// minimise c.x on the unit sphere |x|^2 = 1: x* = -c/|c|, f* = -|c|.
class SphereLinear : public Problem {
 public:
  std::vector<double> c{1.0, -2.0, 3.0, 0.5, -1.0};
  int num_variables() const override { return 5; }
  int num_constraints() const override { return 1; }
  void start_point(span<double> x) const override {
    const double x0[5] = {-0.5, 0.5, -0.5, 0.0, 0.5};
    std::copy(x0, x0 + 5, x.begin());
  }
  double energy(span<const double> x) override {
    double f = 0;
    for (int i = 0; i < 5; ++i) f += c[i] * x[i];
    return f;
  }
  void gradient(span<const double>, span<double> g) override { std::copy(c.begin(), c.end(), g.begin()); }
  void constraints(span<const double> x, span<double> r) override {
    r[0] = -1.0;
    for (int i = 0; i < 5; ++i) r[0] += x[i] * x[i];
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_; }
  void jacobian_values(span<const double> x, span<double> v) override {
    for (int i = 0; i < 5; ++i) v[i] = 2 * x[i];
  }
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_; }
  void hessian_values(span<const double>, double, span<const double> l, span<double> v) override {
    for (int i = 0; i < 5; ++i) v[i] = 2 * l[0];
  }

 private:
  std::vector<SparsityEntry> jac_{{0, 0}, {0, 1}, {0, 2}, {0, 3}, {0, 4}};
  std::vector<SparsityEntry> hess_{{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
};

// Hock-Schittkowski 39: minimise -x1 s.t. x2 - x1^3 - x3^2 = 0, x1^2 - x2 - x4^2 = 0,
// start (2, 2, 2, 2); optimum x* = (1, 1, 0, 0), f* = -1.
class HS39 : public Problem {
 public:
  int num_variables() const override { return 4; }
  int num_constraints() const override { return 2; }
  void start_point(span<double> x) const override { std::fill(x.begin(), x.end(), 2.0); }
  double energy(span<const double> x) override { return -x[0]; }
  void gradient(span<const double>, span<double> g) override {
    g[0] = -1;
    g[1] = g[2] = g[3] = 0;
  }
  void constraints(span<const double> x, span<double> c) override {
    c[0] = x[1] - x[0] * x[0] * x[0] - x[2] * x[2];
    c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_; }
  void jacobian_values(span<const double> x, span<double> v) override {
    v[0] = -3 * x[0] * x[0], v[1] = 1, v[2] = -2 * x[2];
    v[3] = 2 * x[0], v[4] = -1, v[5] = -2 * x[3];
  }
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_; }
  void hessian_values(span<const double> x, double, span<const double> l, span<double> v) override {
    v[0] = -6 * x[0] * l[0] + 2 * l[1];
    v[1] = -2 * l[0];
    v[2] = -2 * l[1];
  }

 private:
  std::vector<SparsityEntry> jac_{{0, 0}, {0, 1}, {0, 2}, {1, 0}, {1, 1}, {1, 3}};
  std::vector<SparsityEntry> hess_{{0, 0}, {2, 2}, {3, 3}};
};

// Hock-Schittkowski 71: bounds 1 <= x <= 5, an inequality x1 x2 x3 x4 >= 25 and an equality
// |x|^2 = 40; start (1, 5, 5, 1); optimum x* = (1, 4.74299963, 3.82114998, 1.37940829),
// f* = 17.0140173 (the published digits).
class HS71 : public Problem {
 public:
  int num_variables() const override { return 4; }
  int num_constraints() const override { return 2; }
  void start_point(span<double> x) const override {
    x[0] = 1, x[1] = 5, x[2] = 5, x[3] = 1;
  }
  void variable_bounds(span<double> lo, span<double> hi) const override {
    std::fill(lo.begin(), lo.end(), 1.0);
    std::fill(hi.begin(), hi.end(), 5.0);
  }
  void constraint_bounds(span<double> cl, span<double> cu) const override {
    cl[0] = 25, cu[0] = std::numeric_limits<double>::infinity();
    cl[1] = cu[1] = 40;
  }
  double energy(span<const double> x) override { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; }
  void gradient(span<const double> x, span<double> g) override {
    g[0] = x[3] * (2 * x[0] + x[1] + x[2]);
    g[1] = x[0] * x[3];
    g[2] = x[0] * x[3] + 1;
    g[3] = x[0] * (x[0] + x[1] + x[2]);
  }
  void constraints(span<const double> x, span<double> c) override {
    c[0] = x[0] * x[1] * x[2] * x[3];
    c[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_; }
  void jacobian_values(span<const double> x, span<double> v) override {
    v[0] = x[1] * x[2] * x[3], v[1] = x[0] * x[2] * x[3], v[2] = x[0] * x[1] * x[3], v[3] = x[0] * x[1] * x[2];
    for (int i = 0; i < 4; ++i) v[4 + i] = 2 * x[i];
  }
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_; }
  void hessian_values(span<const double> x, double of, span<const double> l, span<double> v) override {
    // order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3)
    v[0] = of * 2 * x[3] + 2 * l[1];
    v[1] = of * x[3] + l[0] * x[2] * x[3];
    v[2] = 2 * l[1];
    v[3] = of * x[3] + l[0] * x[1] * x[3];
    v[4] = l[0] * x[0] * x[3];
    v[5] = 2 * l[1];
    v[6] = of * (2 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
    v[7] = of * x[0] + l[0] * x[0] * x[2];
    v[8] = of * x[0] + l[0] * x[0] * x[1];
    v[9] = 2 * l[1];
  }

 private:
  std::vector<SparsityEntry> jac_{{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 0}, {1, 1}, {1, 2}, {1, 3}};
  std::vector<SparsityEntry> hess_{{0, 0}, {1, 0}, {1, 1}, {2, 0}, {2, 1}, {2, 2}, {3, 0}, {3, 1}, {3, 2}, {3, 3}};
};

// HS39 with its Hessian of the Lagrangian multiplied by a wrong factor.
class ScaledHessianHS39 : public HS39 {
 public:
  explicit ScaledHessianHS39(double scale) : scale_(scale) {}
  void hessian_values(span<const double> x, double of, span<const double> l, span<double> v) override {
    HS39::hessian_values(x, of, l, v);
    for (double& e : v) e *= scale_;
  }

 private:
  double scale_;
};

// Inconsistent equalities x1 = 1 and x1 = 2, objective |x|^2.
class Inconsistent : public Problem {
 public:
  int num_variables() const override { return 2; }
  int num_constraints() const override { return 2; }
  void start_point(span<double> x) const override { x[0] = 0.3, x[1] = -0.4; }
  double energy(span<const double> x) override { return x[0] * x[0] + x[1] * x[1]; }
  void gradient(span<const double> x, span<double> g) override { g[0] = 2 * x[0], g[1] = 2 * x[1]; }
  void constraints(span<const double> x, span<double> c) override { c[0] = x[0] - 1, c[1] = x[0] - 2; }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_; }
  void jacobian_values(span<const double>, span<double> v) override { v[0] = v[1] = 1; }
  bool has_hessian() const override { return true; }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hess_; }
  void hessian_values(span<const double>, double of, span<const double>, span<double> v) override {
    v[0] = v[1] = 2 * of;
  }

 private:
  std::vector<SparsityEntry> jac_{{0, 0}, {1, 0}};
  std::vector<SparsityEntry> hess_{{0, 0}, {1, 1}};
};

// Unconstrained extended Rosenbrock in 20 variables from (-1.2, 1, -1.2, 1, ...), with every energy
// evaluation made slow on purpose (2 ms). Limited-memory Ipopt needs about 200 iterations and 1300
// energy evaluations for it, several seconds.
class SlowRosenbrock : public Problem {
 public:
  int num_variables() const override { return 20; }
  int num_constraints() const override { return 0; }
  void start_point(span<double> x) const override {
    for (size_t i = 0; i < x.size(); ++i) x[i] = i % 2 == 0 ? -1.2 : 1.0;
  }
  double energy(span<const double> x) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    double f = 0;
    for (size_t i = 0; i + 1 < x.size(); ++i)
      f += 100 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1 - x[i], 2);
    return f;
  }
  void gradient(span<const double> x, span<double> g) override {
    std::fill(g.begin(), g.end(), 0.0);
    for (size_t i = 0; i + 1 < x.size(); ++i) {
      const double d = x[i + 1] - x[i] * x[i];
      g[i] += -400 * x[i] * d - 2 * (1 - x[i]);
      g[i + 1] += 200 * d;
    }
  }
  void constraints(span<const double>, span<double>) override {}
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jac_; }
  void jacobian_values(span<const double>, span<double>) override {}

 private:
  std::vector<SparsityEntry> jac_;
};

// HS39 without a Hessian, and with a gradient that throws from its `throw_after`-th call on.
class ThrowingHS39 : public HS39 {
 public:
  explicit ThrowingHS39(int throw_after) : throw_after_(throw_after) {}
  bool has_hessian() const override { return false; }
  void gradient(span<const double> x, span<double> g) override {
    if (++calls_ >= throw_after_) throw std::runtime_error("gradient exploded on purpose");
    HS39::gradient(x, g);
  }

 private:
  int throw_after_;
  int calls_ = 0;
};

double max_violation_at(Problem& p, const std::vector<double>& x) {
  const int m = p.num_constraints();
  std::vector<double> c(m), cl(m), cu(m);
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return iss::max_violation(c, cl, cu);
}

std::vector<double> start_of(const Problem& p) {
  std::vector<double> x(p.num_variables());
  p.start_point(x);
  return x;
}

bool all_finite(const std::vector<double>& x) {
  return std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); });
}

SolverOptions tight() {
  SolverOptions o;
  o.tolerance = 1e-10;
  o.constraint_tolerance = 1e-10;
  return o;
}

}  // namespace

TEST_CASE("test problems have correct derivatives", "[ipopt]") {
  SphereLinear sphere;
  HS39 hs39;
  HS71 hs71;
  Inconsistent inc;
  check_derivatives(sphere, {0.3, -0.2, 0.9, 0.1, 0.4}, {1.3});
  check_derivatives(hs39, {1.3, 0.7, -0.4, 0.6}, {-0.8, 1.7});
  check_derivatives(hs71, {1.2, 4.1, 3.3, 1.9}, {0.6, -1.1});
  check_derivatives(inc, {0.3, -0.4}, {0.5, -0.2});
}

TEST_CASE("ipopt solves equality-constrained problems with known optima in both modes", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  CAPTURE(exact);

  SECTION("linear objective on the unit sphere") {
    SphereLinear p;
    const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, exact);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(r.message == "Optimal Solution Found.");
    double norm_c = 0;
    for (double ci : p.c) norm_c += ci * ci;
    norm_c = std::sqrt(norm_c);
    REQUIRE(r.x.size() == 5);
    for (int i = 0; i < 5; ++i) CHECK(r.x[i] == Approx(-p.c[i] / norm_c).margin(1e-8));
    CHECK(p.energy(r.x) == Approx(-norm_c).margin(1e-8));
    CHECK(max_violation_at(p, r.x) <= 1e-8);
  }

  SECTION("Hock-Schittkowski 39") {
    HS39 p;
    const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, exact);
    REQUIRE(r.exit == SolverExit::Success);
    const double xs[4] = {1, 1, 0, 0};
    REQUIRE(r.x.size() == 4);
    for (int i = 0; i < 4; ++i) CHECK(r.x[i] == Approx(xs[i]).margin(1e-8));
    CHECK(max_violation_at(p, r.x) <= 1e-8);
  }
}

TEST_CASE("ipopt honours variable bounds and inequality constraints (HS71)", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  // Ipopt's default bound_relax_factor = 1e-8 lets it work against bounds relaxed by 1e-8 and then
  // project x back onto the original variable bounds, which moves the constraints by ~1e-8 (here
  // x1 = 1 - 1e-8 is projected to 1 and |x|^2 moves by 2e-8). Without the relaxation the point
  // is feasible to the constraint tolerance.
  const bool relaxed = GENERATE(true, false);
  CAPTURE(exact, relaxed);
  HS71 p;
  SolverOptions o = tight();
  if (!relaxed) o.extra = {{"bound_relax_factor", "0"}};
  const SolverReport r = iss::solve_with_ipopt(p, o, {}, exact);
  REQUIRE(r.exit == SolverExit::Success);
  const double xs[4] = {1.0, 4.74299963, 3.82114998, 1.37940829};
  for (int i = 0; i < 4; ++i) {
    CHECK(r.x[i] == Approx(xs[i]).margin(1e-6));
    CHECK(r.x[i] >= 1.0);
    CHECK(r.x[i] <= 5.0);
  }
  CHECK(r.x[0] == Approx(1.0).margin(1e-8));  // the active lower bound
  CHECK(p.energy(r.x) == Approx(17.0140173).margin(1e-6));
  if (relaxed)
    CHECK(max_violation_at(p, r.x) <= 4e-8);
  else
    CHECK(max_violation_at(p, r.x) <= 1e-9);
}

TEST_CASE("exact Hessian converges in few iterations; limited-memory history ends at the optimum", "[ipopt]") {
  HS39 p;
  const SolverReport ex = iss::solve_with_ipopt(p, tight(), {}, true);
  REQUIRE(ex.exit == SolverExit::Success);
  CHECK(ex.iterations <= 30);
  CHECK(ex.iterations == ex.history.back().iteration);

  const SolverReport lm = iss::solve_with_ipopt(p, tight(), {}, false);
  REQUIRE(lm.exit == SolverExit::Success);
  REQUIRE(!lm.history.empty());
  CHECK(lm.history.back().iteration == lm.iterations);
  CHECK(lm.history.back().energy == Approx(-1.0).margin(1e-8));
  CHECK(lm.history.back().max_violation <= 1e-8);
  CHECK(lm.history.front().max_violation > 1.0);  // HS39's start point is far from feasible

  // The bound has teeth: the same solve with a Hessian off by a factor does not meet it.
  for (double scale : {0.5, 2.0}) {
    CAPTURE(scale);
    ScaledHessianHS39 wrong(scale);
    SolverOptions o = tight();
    o.max_iterations = 60;
    const SolverReport w = iss::solve_with_ipopt(wrong, o, {}, true);
    CHECK_FALSE((w.exit == SolverExit::Success && w.iterations <= 30));
  }
}

TEST_CASE("max_iterations = 2 gives IterationLimit and a point", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  HS39 p;
  SolverOptions o = tight();
  o.max_iterations = 2;
  const SolverReport r = iss::solve_with_ipopt(p, o, {}, exact);
  CHECK(r.exit == SolverExit::IterationLimit);
  CHECK(r.message == "Maximum Number of Iterations Exceeded.");
  CHECK(r.iterations == 2);
  REQUIRE(r.x.size() == 4);
  CHECK(all_finite(r.x));
  CHECK(r.x != start_of(p));  // the final iterate, not the start point
  REQUIRE(r.history.size() == 3);  // iterations 0, 1, 2
  CHECK(r.history.back().iteration == 2);
  // The returned point is the iterate the last record describes.
  CHECK(r.history.back().energy == Approx(p.energy(r.x)).margin(1e-12));
}

TEST_CASE("a wall-clock time limit stops a slow solve with TimeLimit", "[ipopt]") {
  SlowRosenbrock p;
  SolverOptions o = tight();
  o.time_limit_s = 0.1;  // a few iterations fit, not the whole solve
  const SolverReport r = iss::solve_with_ipopt(p, o, {}, false);
  CHECK(r.exit == SolverExit::TimeLimit);
  CHECK(r.message.find("time limit") != std::string::npos);
  REQUIRE(r.x.size() == 20);
  CHECK(all_finite(r.x));
  REQUIRE(r.history.size() >= 3);
  // Stopped at the first iteration past the limit, not before and not long after.
  CHECK(r.history.back().time_s > o.time_limit_s);
  CHECK(r.history[r.history.size() - 2].time_s <= o.time_limit_s);
  CHECK(r.wall_time_s >= o.time_limit_s);
  CHECK(r.wall_time_s < o.time_limit_s + 1.0);
  CHECK(r.iterations == r.history.back().iteration);
}

TEST_CASE("the history and the observer see the same non-decreasing records", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  HS39 p;  // no bounds, so iteration 0 is the start point itself (Ipopt pushes points off bounds)
  std::vector<iss::IterationRecord> seen;
  const SolverReport r =
      iss::solve_with_ipopt(p, tight(), [&](const iss::IterationRecord& rec) { seen.push_back(rec); }, exact);
  REQUIRE(r.exit == SolverExit::Success);
  REQUIRE(!r.history.empty());
  REQUIRE(seen.size() == r.history.size());
  CHECK(r.history.front().iteration == 0);
  CHECK(r.history.front().energy == Approx(p.energy(start_of(p))));
  for (size_t k = 0; k < r.history.size(); ++k) {
    CHECK(seen[k].iteration == r.history[k].iteration);
    CHECK(seen[k].energy == r.history[k].energy);
    CHECK(seen[k].time_s == r.history[k].time_s);
    CHECK(r.history[k].evaluations == 0);
    CHECK(r.history[k].time_s >= 0.0);
    CHECK(r.history[k].time_s <= r.wall_time_s);
    if (k > 0) {
      CHECK(r.history[k].iteration >= r.history[k - 1].iteration);
      CHECK(r.history[k].time_s >= r.history[k - 1].time_s);
    }
  }
  CHECK(r.history.back().iteration == r.iterations);
  CHECK(r.history.back().energy == Approx(-1.0).margin(1e-8));
}

TEST_CASE("an infeasible problem does not report Success", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  Inconsistent p;
  const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, exact);
  CAPTURE(exact, r.message, iss::to_string(r.exit));
  CHECK(r.exit != SolverExit::Success);
  CHECK(!r.message.empty());
  REQUIRE(r.x.size() == 2);
  CHECK(all_finite(r.x));
  CHECK(max_violation_at(p, r.x) >= 0.5 - 1e-9);  // no point violates both by less than 1/2
}

TEST_CASE("extra options are passed through, bad ones fail with a message", "[ipopt]") {
  HS39 p;
  const auto x0 = start_of(p);

  SECTION("unknown name") {
    SolverOptions o = tight();
    o.extra = {{"no_such_ipopt_option", "3"}};
    const SolverReport r = iss::solve_with_ipopt(p, o, {}, true);
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find("no_such_ipopt_option") != std::string::npos);
    CHECK(r.x == x0);
    CHECK(r.history.empty());
  }
  SECTION("values of the wrong kind or out of range") {
    const auto [name, value] = GENERATE(table<std::string, std::string>({{"tol", "abc"},
                                                                        {"max_iter", "2.5"},
                                                                        {"max_iter", "-1"},
                                                                        {"mu_strategy", "sideways"},
                                                                        {"tol", ""},
                                                                        {"hessian_approximation", "exact"}}));
    CAPTURE(name, value);
    SolverOptions o = tight();
    o.extra[name] = value;
    const SolverReport r = iss::solve_with_ipopt(p, o, {}, true);
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find(name) != std::string::npos);
    CHECK(r.x == x0);
  }
  SECTION("rejected SolverOptions values") {
    SolverOptions o = tight();
    SECTION("tolerance") { o.tolerance = -1; }
    SECTION("max_iterations") { o.max_iterations = -3; }
    const SolverReport r = iss::solve_with_ipopt(p, o, {}, true);
    CHECK(r.exit == SolverExit::Failure);
    CHECK(r.message.find("rejected") != std::string::npos);
    CHECK(r.x == x0);
  }
  SECTION("valid integer, numeric and string options take effect") {
    SolverOptions o = tight();
    o.extra = {{"max_iter", "1"}};  // overrides options.max_iterations
    const SolverReport r1 = iss::solve_with_ipopt(p, o, {}, true);
    CHECK(r1.exit == SolverExit::IterationLimit);
    CHECK(r1.iterations == 1);

    SolverOptions o2 = tight();
    o2.extra = {{"mu_strategy", "adaptive"}, {"mu_init", "1e-3"}};
    const SolverReport r2 = iss::solve_with_ipopt(p, o2, {}, true);
    CHECK(r2.exit == SolverExit::Success);
    CHECK(r2.x[0] == Approx(1.0).margin(1e-8));

    SolverOptions o3 = tight();
    // numeric, overriding options.tolerance: a looser stop, so fewer iterations
    o3.extra = {{"tol", "1e-2"}, {"constr_viol_tol", "1e-2"}};
    const SolverReport r3 = iss::solve_with_ipopt(p, o3, {}, true);
    const SolverReport r4 = iss::solve_with_ipopt(p, tight(), {}, true);
    CHECK(r3.exit == SolverExit::Success);
    CHECK(r3.iterations < r4.iterations);
  }
}

TEST_CASE("problem exceptions and missing Hessians are reported, never thrown", "[ipopt]") {
  SECTION("exception at the start point") {
    ThrowingHS39 p(1);
    SolverReport r;
    REQUIRE_NOTHROW(r = iss::solve_with_ipopt(p, tight(), {}, false));
    CHECK(r.exit == SolverExit::Failure);
    CHECK(r.message.find("gradient exploded on purpose") != std::string::npos);
    CHECK(r.x == start_of(p));
  }
  SECTION("exception mid-solve") {
    ThrowingHS39 p(5);
    SolverReport r;
    REQUIRE_NOTHROW(r = iss::solve_with_ipopt(p, tight(), {}, false));
    CHECK(r.exit == SolverExit::Failure);
    CHECK(r.message.find("gradient exploded on purpose") != std::string::npos);
    REQUIRE(r.x.size() == 4);
    CHECK(all_finite(r.x));
    CHECK(!r.history.empty());
  }
  SECTION("exact mode on a problem without a Hessian") {
    ThrowingHS39 p(1000000);
    const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, true);
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.x == start_of(p));
  }
  SECTION("an observer that throws stops the solve") {
    HS39 p;
    const SolverReport r = iss::solve_with_ipopt(
        p, tight(), [](const iss::IterationRecord& rec) {
          if (rec.iteration == 3) throw std::runtime_error("observer gave up");
        },
        true);
    CHECK(r.exit == SolverExit::Failure);
    CHECK(r.message.find("observer gave up") != std::string::npos);
    CHECK(r.history.size() == 4);
    CHECK(r.iterations == 3);
  }
}

TEST_CASE("the Hessian is evaluated in exact mode only", "[ipopt]") {
  HS71 inner;
  iss::CountingProblem exact_p(inner), lm_p(inner);
  REQUIRE(iss::solve_with_ipopt(exact_p, tight(), {}, true).exit == SolverExit::Success);
  REQUIRE(iss::solve_with_ipopt(lm_p, tight(), {}, false).exit == SolverExit::Success);
  CHECK(exact_p.counts().hessian > 0);
  CHECK(lm_p.counts().hessian == 0);
  CHECK(lm_p.counts().gradient > 0);
  CHECK(lm_p.counts().jacobian > 0);
}
