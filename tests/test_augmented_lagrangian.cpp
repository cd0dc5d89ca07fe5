// The augmented-Lagrangian back-ends (ceres-al, ceres-penalty, gsl-al) on small equality-constrained
// problems whose optima are known in closed form.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "iss/solvers/augmented_lagrangian.hpp"
#include "iss/problem.hpp"

namespace {

using iss::Problem;
using iss::SolverExit;
using iss::SolverOptions;
using iss::SolverReport;
using iss::SparsityEntry;

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

double norm2(const std::vector<double>& v) { return std::sqrt(std::inner_product(v.begin(), v.end(), v.begin(), 0.0)); }

// f = 1/2 |x - a|^2, offered as residuals r = x - a when `residuals` is set.
class DistanceEnergy : public Problem {
 public:
  DistanceEnergy(std::vector<double> a, std::vector<double> x0, bool residuals)
      : a_(std::move(a)), x0_(std::move(x0)), residuals_(residuals) {
    for (int i = 0; i < static_cast<int>(a_.size()); ++i) rs_.push_back({i, i});
  }
  int num_variables() const override { return static_cast<int>(a_.size()); }
  void start_point(std::span<double> x) const override { std::copy(x0_.begin(), x0_.end(), x.begin()); }
  double energy(std::span<const double> x) override {
    double f = 0;
    for (size_t i = 0; i < a_.size(); ++i) f += 0.5 * (x[i] - a_[i]) * (x[i] - a_[i]);
    return f;
  }
  void gradient(std::span<const double> x, std::span<double> g) override {
    for (size_t i = 0; i < a_.size(); ++i) g[i] = x[i] - a_[i];
  }
  int num_energy_residuals() const override { return residuals_ ? num_variables() : 0; }
  void energy_residuals(std::span<const double> x, std::span<double> r) override {
    if (!residuals_) Problem::energy_residuals(x, r);
    note(x, last_r_, residual_calls, repeated_residual_calls);
    for (size_t i = 0; i < a_.size(); ++i) r[i] = x[i] - a_[i];
  }
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override { return rs_; }
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> v) override {
    note(x, last_j_, jacobian_calls, repeated_jacobian_calls);
    std::fill(v.begin(), v.end(), 1.0);
  }
  // Residual (Jacobian) evaluations, and how many were at the same point as the one before.
  int residual_calls = 0, repeated_residual_calls = 0, jacobian_calls = 0, repeated_jacobian_calls = 0;

 protected:
  static void note(std::span<const double> x, std::vector<double>& last, int& calls, int& repeats) {
    ++calls;
    if (std::equal(x.begin(), x.end(), last.begin(), last.end())) ++repeats;
    last.assign(x.begin(), x.end());
  }
  std::vector<double> last_r_, last_j_;
  std::vector<double> a_, x0_;
  bool residuals_;
  std::vector<SparsityEntry> rs_;
};

// Projection onto the sphere |x| = R, written as the constraint |x|^2 with cl = cu = R^2.
// Optimum R a / |a|. Variants: the constraint as an inequality, finite variable bounds, and the
// Jacobian entry of x_0 split into two triplets (which back-ends must sum).
class SphereProjection : public DistanceEnergy {
 public:
  struct Variant {
    bool residuals = true, inequality = false, bounded = false, split_entry = false;
    double radius = 1.0;
  };
  SphereProjection(std::vector<double> a, std::vector<double> x0, Variant v)
      : DistanceEnergy(std::move(a), std::move(x0), v.residuals), v_(v) {
    if (v.split_entry) js_.push_back({0, 0});
    for (int i = 0; i < num_variables(); ++i) js_.push_back({0, i});
  }
  std::vector<double> optimum() const {
    std::vector<double> x = a_;
    const double s = v_.radius / norm2(a_);
    for (double& xi : x) xi *= s;
    return x;
  }
  int num_constraints() const override { return 1; }
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override {
    Problem::variable_bounds(lo, hi);
    if (v_.bounded) hi[0] = 10.0;
  }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    cl[0] = v_.inequality ? -std::numeric_limits<double>::infinity() : v_.radius * v_.radius;
    cu[0] = v_.radius * v_.radius;
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = 0;
    for (size_t i = 0; i < a_.size(); ++i) c[0] += x[i] * x[i];
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    size_t e = 0;
    if (v_.split_entry) {
      v[e++] = 0.5 * x[0];  // 2 x_0 = 0.5 x_0 + 1.5 x_0
      v[e++] = 1.5 * x[0];
      for (size_t i = 1; i < a_.size(); ++i) v[e++] = 2 * x[i];
    } else {
      for (size_t i = 0; i < a_.size(); ++i) v[e++] = 2 * x[i];
    }
  }

 private:
  Variant v_;
  std::vector<SparsityEntry> js_;
};

// K independent pairs (x_2i, x_2i+1), each on the unit circle: sparse rows of two variables each.
// Optimum: each pair of a normalised.
class CirclePairs : public DistanceEnergy {
 public:
  CirclePairs(std::vector<double> a, std::vector<double> x0) : DistanceEnergy(std::move(a), std::move(x0), true) {
    for (int k = 0; k < num_constraints(); ++k) {
      js_.push_back({k, 2 * k});
      js_.push_back({k, 2 * k + 1});
    }
  }
  std::vector<double> optimum() const {
    std::vector<double> x = a_;
    for (int k = 0; k < num_constraints(); ++k) {
      const double r = std::hypot(a_[2 * k], a_[2 * k + 1]);
      x[2 * k] /= r;
      x[2 * k + 1] /= r;
    }
    return x;
  }
  int num_constraints() const override { return num_variables() / 2; }
  void constraints(std::span<const double> x, std::span<double> c) override {
    for (int k = 0; k < num_constraints(); ++k) c[k] = x[2 * k] * x[2 * k] + x[2 * k + 1] * x[2 * k + 1] - 1.0;
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    for (size_t e = 0; e < js_.size(); ++e) v[e] = 2 * x[js_[e].col];
  }

 private:
  std::vector<SparsityEntry> js_;
};

// Two coupled rows: |x|^2 = 1 and sum x = s. The feasible set is a circle of centre (s/n) 1 and
// radius sqrt(1 - s^2/n) in the hyperplane; the optimum is the centre plus that radius times the
// direction of a's projection onto the hyperplane, away from the centre.
class SpherePlane : public DistanceEnergy {
 public:
  SpherePlane(std::vector<double> a, std::vector<double> x0, double s)
      : DistanceEnergy(std::move(a), std::move(x0), true), s_(s) {
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < num_variables(); ++i) js_.push_back({k, i});
  }
  std::vector<double> optimum() const {
    const int n = num_variables();
    const double mean_shift = (std::accumulate(a_.begin(), a_.end(), 0.0) - s_) / n;
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) d[i] = a_[i] - mean_shift - s_ / n;
    const double radius = std::sqrt(1.0 - s_ * s_ / n), dn = norm2(d);
    std::vector<double> x(n);
    for (int i = 0; i < n; ++i) x[i] = s_ / n + radius * d[i] / dn;
    return x;
  }
  int num_constraints() const override { return 2; }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = -1.0;
    c[1] = -s_;
    for (size_t i = 0; i < a_.size(); ++i) {
      c[0] += x[i] * x[i];
      c[1] += x[i];
    }
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    const size_t n = a_.size();
    for (size_t i = 0; i < n; ++i) {
      v[i] = 2 * x[i];
      v[n + i] = 1.0;
    }
  }

 private:
  double s_;
  std::vector<SparsityEntry> js_;
};

// min x0 + x1 on the circle x0^2 + x1^2 = 2: optimum (-1, -1), multiplier 1/2. Not a least-squares
// energy, so only gsl-al can take it. `nan_energy` makes the energy NaN everywhere.
class LinearOnCircle : public Problem {
 public:
  explicit LinearOnCircle(bool nan_energy = false) : nan_(nan_energy) {}
  int num_variables() const override { return 2; }
  int num_constraints() const override { return 1; }
  void start_point(std::span<double> x) const override {
    x[0] = 1.2;
    x[1] = -0.3;
  }
  double energy(std::span<const double> x) override {
    return nan_ ? std::numeric_limits<double>::quiet_NaN() : x[0] + x[1];
  }
  void gradient(std::span<const double>, std::span<double> g) override { g[0] = g[1] = 1.0; }
  void constraints(std::span<const double> x, std::span<double> c) override { c[0] = x[0] * x[0] + x[1] * x[1] - 2.0; }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    v[0] = 2 * x[0];
    v[1] = 2 * x[1];
  }

 private:
  bool nan_;
  std::vector<SparsityEntry> js_{{0, 0}, {0, 1}};
};

double violation(Problem& p, const std::vector<double>& x) {
  const int m = p.num_constraints();
  std::vector<double> c(m), cl(m), cu(m);
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return iss::max_violation(c, cl, cu);
}

// The relative Lagrangian-gradient tolerance is the workbench's optimality_tol (1e-8): both inner
// solvers accept steps by comparing values of L_A, which bounds the attainable gradient at about
// sqrt(eps |f*| |H|) (~3e-9 on these problems), so 1e-10 is out of their reach by construction.
SolverOptions tight_options(int max_iterations = 60) {
  SolverOptions o;
  o.tolerance = 1e-8;
  o.constraint_tolerance = 1e-10;
  o.max_iterations = max_iterations;
  o.time_limit_s = 60;
  o.verbose = std::getenv("ISS_TEST_VERBOSE") != nullptr;
  return o;
}

struct Backend {
  const char* name;
  SolverReport (*solve)(Problem&, const SolverOptions&, const iss::IterationObserver&);
};
const Backend kCeresAl{"ceres-al", iss::solve_with_ceres_al};
const Backend kCeresPenalty{"ceres-penalty", iss::solve_with_ceres_penalty};
const Backend kGslAl{"gsl-al", iss::solve_with_gsl_al};
const Backend kAll[] = {kCeresAl, kCeresPenalty, kGslAl};

void check_history(const SolverReport& r) {
  REQUIRE_FALSE(r.history.empty());
  CHECK(static_cast<int>(r.history.size()) == r.iterations);
  for (size_t i = 0; i < r.history.size(); ++i) {
    CHECK(r.history[i].iteration == static_cast<int>(i) + 1);
    if (i > 0) CHECK(r.history[i].time_s >= r.history[i - 1].time_s);
  }
  CHECK(r.history.back().time_s <= r.wall_time_s);
}

// Success, or the documented stall at rounding level (the point is then checked all the same).
bool success_or_stall(const SolverReport& r) {
  return r.exit == SolverExit::Success ||
         (r.exit == SolverExit::Failure && r.message.find("stalled") != std::string::npos);
}

// ceres-al must certify the optimum. The other two need not, for measured reasons:
//  - ceres-penalty: its multiplier estimate rho c carries the rounding error of c times rho
//    (rho ~ 1e9 here), so the relative Lagrangian gradient stalls near 1e-6;
//  - gsl-al: the line search of bfgs2 rejects steps whose decrease of L_A is below the resolution
//    of its value (falpha >= fa), which stalls the gradient near sqrt(eps |L_A| |H|) ~ 1e-7 once
//    rho has grown;
// both then end "stalled" (Failure) with the point still within the accuracy required here.
template <class P>
void expect_optimum(P& problem, const Backend& b) {
  int calls = 0;
  const SolverReport r = b.solve(problem, tight_options(), [&](const iss::IterationRecord&) { ++calls; });
  INFO(b.name << ": " << r.message);
  if (b.solve == kCeresAl.solve) CHECK(r.exit == SolverExit::Success);
  else CHECK(success_or_stall(r));
  CHECK(max_abs_diff(r.x, problem.optimum()) <= 1e-7);
  CHECK(violation(problem, r.x) <= 1e-9);
  CHECK(calls == static_cast<int>(r.history.size()));
  check_history(r);
  CHECK(r.message.find("inner iterations") != std::string::npos);
}

const std::vector<double> kA5{0.9, -0.5, 0.7, 0.3, -0.4};
const std::vector<double> kX5{0.5, 0.5, 0.5, 0.5, 0.5};

}  // namespace

TEST_CASE("augmented Lagrangian back-ends project onto a sphere", "[auglag]") {
  for (const Backend& b : kAll) {
    SECTION(b.name) {
      SphereProjection p(kA5, kX5, {});
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("augmented Lagrangian back-ends honour a non-zero equality level and split Jacobian entries", "[auglag]") {
  SphereProjection::Variant v;
  v.radius = 1.5;
  v.split_entry = true;
  for (const Backend& b : kAll) {
    SECTION(b.name) {
      SphereProjection p(kA5, kX5, v);
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("augmented Lagrangian back-ends solve sparse rows: points on circles", "[auglag]") {
  const std::vector<double> a{1.3, 0.4, -0.2, 0.9, 0.05, -0.8, -1.1, -0.6};
  const std::vector<double> x0{1, 0, 0, 1, 0.5, -0.5, -1.2, 0.1};
  for (const Backend& b : kAll) {
    SECTION(b.name) {
      CirclePairs p(a, x0);
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("augmented Lagrangian back-ends solve two coupled constraints", "[auglag]") {
  const std::vector<double> a{0.8, -0.3, 0.6, 0.1};
  const std::vector<double> x0{0.2, 0.2, 0.2, 0.2};
  for (const Backend& b : kAll) {
    SECTION(b.name) {
      SpherePlane p(a, x0, 0.5);
      // The closed form is feasible and stationary (checked here, so the expected point is right).
      const auto xs = p.optimum();
      CHECK(violation(p, xs) <= 1e-14);
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("gsl-al minimises a non-least-squares energy; the Ceres back-ends refuse it", "[auglag]") {
  LinearOnCircle p;
  const SolverReport r = iss::solve_with_gsl_al(p, tight_options(), nullptr);
  INFO(r.message);
  CHECK(success_or_stall(r));
  CHECK(r.x[0] == Approx(-1.0).margin(1e-7));
  CHECK(r.x[1] == Approx(-1.0).margin(1e-7));
  CHECK(violation(p, r.x) <= 1e-9);
  check_history(r);

  for (const Backend& b : {kCeresAl, kCeresPenalty}) {
    const SolverReport rc = b.solve(p, tight_options(), nullptr);
    INFO(b.name << ": " << rc.message);
    CHECK(rc.exit == SolverExit::Refused);
    CHECK(rc.message.find("least-squares") != std::string::npos);
    CHECK(rc.x == std::vector<double>{1.2, -0.3});
    CHECK(rc.history.empty());
  }
}

TEST_CASE("augmented Lagrangian back-ends refuse inequality rows and variable bounds", "[auglag]") {
  SphereProjection::Variant ineq;
  ineq.inequality = true;
  SphereProjection::Variant bounded;
  bounded.bounded = true;
  for (const Backend& b : kAll) {
    SphereProjection pi(kA5, kX5, ineq), pb(kA5, kX5, bounded);
    const SolverReport ri = b.solve(pi, tight_options(), nullptr);
    const SolverReport rb = b.solve(pb, tight_options(), nullptr);
    INFO(b.name << ": " << ri.message << " | " << rb.message);
    CHECK(ri.exit == SolverExit::Refused);
    CHECK(ri.message.find("cl != cu") != std::string::npos);
    CHECK(rb.exit == SolverExit::Refused);
    CHECK(rb.message.find("bounds") != std::string::npos);
    CHECK(ri.x == kX5);
  }
}

TEST_CASE("a one-iteration budget stops with IterationLimit", "[auglag]") {
  for (const Backend& b : kAll) {
    SphereProjection p(kA5, kX5, {});
    const SolverReport r = b.solve(p, tight_options(1), nullptr);
    INFO(b.name << ": " << r.message);
    CHECK(r.exit == SolverExit::IterationLimit);
    CHECK(r.iterations == 1);
    REQUIRE(r.history.size() == 1);
    // report.x is the last iterate: the one the history describes, and no longer the start.
    CHECK(violation(p, r.x) == Approx(r.history.back().max_violation).epsilon(1e-12));
    CHECK(p.energy(r.x) == Approx(r.history.back().energy).epsilon(1e-12));
    CHECK(max_abs_diff(r.x, kX5) > 1e-3);
  }
}

TEST_CASE("a zero time limit stops with TimeLimit at the start point", "[auglag]") {
  for (const Backend& b : kAll) {
    SphereProjection p(kA5, kX5, {});
    SolverOptions o = tight_options();
    o.time_limit_s = 0;
    const SolverReport r = b.solve(p, o, nullptr);
    INFO(b.name << ": " << r.message);
    CHECK(r.exit == SolverExit::TimeLimit);
    CHECK(r.iterations == 0);
    CHECK(r.x == kX5);
  }
}

TEST_CASE("a NaN energy gives Diverged, not an exception", "[auglag]") {
  LinearOnCircle p(true);
  SolverReport r;
  REQUIRE_NOTHROW(r = iss::solve_with_gsl_al(p, tight_options(), nullptr));
  CHECK(r.exit == SolverExit::Diverged);
  CHECK(r.x.size() == 2);
}

TEST_CASE("the quadratic penalty needs more outer iterations than the augmented Lagrangian", "[auglag]") {
  // Same problem, same options, same inner solver: only the multiplier update differs.
  SphereProjection pa(kA5, kX5, {}), pp(kA5, kX5, {});
  const SolverReport al = iss::solve_with_ceres_al(pa, tight_options(), nullptr);
  const SolverReport pen = iss::solve_with_ceres_penalty(pp, tight_options(), nullptr);
  INFO("ceres-al: " << al.message);
  INFO("ceres-penalty: " << pen.message);
  const double err_al = max_abs_diff(al.x, pa.optimum()), err_pen = max_abs_diff(pen.x, pp.optimum());
  INFO("error al " << err_al << ", penalty " << err_pen);
  REQUIRE(al.exit == SolverExit::Success);
  CHECK(pen.iterations > al.iterations);
  // At the augmented Lagrangian's own budget the penalty method is still short of the tolerance.
  const SolverReport pen_short = iss::solve_with_ceres_penalty(pp, tight_options(al.iterations), nullptr);
  INFO("ceres-penalty at " << al.iterations << " outer iterations: " << pen_short.message);
  CHECK(pen_short.exit == SolverExit::IterationLimit);
  CHECK(violation(pp, pen_short.x) > violation(pa, al.x));
}

TEST_CASE("the Ceres back-ends evaluate each point once for all residual rows", "[auglag]") {
  // 8 energy rows and 4 constraint rows: a row-wise evaluation would repeat every point 12 times.
  const std::vector<double> a{1.3, 0.4, -0.2, 0.9, 0.05, -0.8, -1.1, -0.6};
  const std::vector<double> x0{1, 0, 0, 1, 0.5, -0.5, -1.2, 0.1};
  for (const Backend& b : {kCeresAl, kCeresPenalty}) {
    CirclePairs p(a, x0);
    const SolverReport r = b.solve(p, tight_options(), nullptr);
    INFO(b.name << ": " << r.message << "; residual calls " << p.residual_calls << ", jacobian calls "
                << p.jacobian_calls);
    CHECK(p.residual_calls > r.iterations);
    CHECK(p.jacobian_calls > r.iterations);
    // Consecutive calls at one point happen only across a new Ceres solve (one per outer iteration).
    CHECK(p.repeated_residual_calls <= r.iterations);
    CHECK(p.repeated_jacobian_calls <= r.iterations);
  }
}

// Not part of the suite: prints the numbers behind the comparison (run with "[.auglag-numbers]").
TEST_CASE("augmented Lagrangian numbers", "[.auglag-numbers]") {
  auto row = [](const char* problem, const Backend& b, const SolverReport& r, double err, double viol) {
    std::printf("%-14s %-14s %-15s outer %3d  err %.2e  viol %.2e  | %s\n", problem, b.name, iss::to_string(r.exit),
                r.iterations, err, viol, r.message.c_str());
  };
  for (const Backend& b : kAll) {
    for (int budget : {60, 7}) {
      SphereProjection p(kA5, kX5, {});
      const SolverReport r = b.solve(p, tight_options(budget), nullptr);
      row(budget == 60 ? "sphere" : "sphere@7", b, r, max_abs_diff(r.x, p.optimum()), violation(p, r.x));
    }
    const std::vector<double> a{1.3, 0.4, -0.2, 0.9, 0.05, -0.8, -1.1, -0.6};
    const std::vector<double> x0{1, 0, 0, 1, 0.5, -0.5, -1.2, 0.1};
    CirclePairs pc(a, x0);
    const SolverReport rc = b.solve(pc, tight_options(), nullptr);
    row("circles", b, rc, max_abs_diff(rc.x, pc.optimum()), violation(pc, rc.x));
    SpherePlane ps({0.8, -0.3, 0.6, 0.1}, {0.2, 0.2, 0.2, 0.2}, 0.5);
    const SolverReport rs = b.solve(ps, tight_options(), nullptr);
    row("sphere-plane", b, rs, max_abs_diff(rs.x, ps.optimum()), violation(ps, rs.x));
  }
  LinearOnCircle pl;
  const SolverReport rl = iss::solve_with_gsl_al(pl, tight_options(), nullptr);
  row("linear-circle", kGslAl, rl, std::max(std::abs(rl.x[0] + 1), std::abs(rl.x[1] + 1)), violation(pl, rl.x));
  SUCCEED();
}

TEST_CASE("a feasible start takes the curvature-balanced initial penalty and still converges", "[auglag]") {
  const std::vector<double> feasible{0.0, 0.6, 0.0, 0.8, 0.0};  // on the unit sphere
  for (const Backend& b : {kCeresAl, kGslAl}) {
    SphereProjection p(kA5, feasible, {});
    SolverOptions o = tight_options();
    o.extra["rho0"] = "0";  // the start rule (ceres-al's tuned default starts at a given rho0)
    const SolverReport r = b.solve(p, o, nullptr);
    INFO(b.name << ": " << r.message);
    CHECK(r.message.find("curvature balance") != std::string::npos);
    CHECK(success_or_stall(r));
    CHECK(max_abs_diff(r.x, p.optimum()) <= 1e-7);
    CHECK(violation(p, r.x) <= 1e-9);
  }
}
