// NLopt back-ends on small problems with known optima, and on the ways they must fail.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "iss/problem.hpp"
#include "iss/solvers/nlopt_solvers.hpp"
#include "problems.hpp"

using namespace iss;
using namespace iss::test;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Inequalities and bounds: min (x1 - 2)^2 + (x2 - 1)^2 s.t. -1 <= x1 + x2 <= 2 (upper side active),
// x1^2 + x2^2 >= 0.5 (inactive), x2 >= 0.7 (bound, active). KKT with multipliers 1.4 (sum) and 0.8
// (bound): x* = (1.3, 0.7), f* = 0.58.
class RangeAndBound : public SmallProblem {
 public:
  RangeAndBound() : SmallProblem({0.0, 1.0}, 2, dense_structure(2, 2), {}) {}
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override {
    lo[0] = -kInf, lo[1] = 0.7, hi[0] = hi[1] = kInf;
  }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    cl[0] = -1, cu[0] = 2, cl[1] = 0.5, cu[1] = kInf;
  }
  double energy(std::span<const double> x) override { return (x[0] - 2) * (x[0] - 2) + (x[1] - 1) * (x[1] - 1); }
  void gradient(std::span<const double> x, std::span<double> g) override { g[0] = 2 * (x[0] - 2), g[1] = 2 * (x[1] - 1); }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = x[0] + x[1];
    c[1] = x[0] * x[0] + x[1] * x[1];
  }
  void jacobian_values(std::span<const double> x, std::span<double> J) override {
    J[0] = 1, J[1] = 1, J[2] = 2 * x[0], J[3] = 2 * x[1];
  }
};

// An equality together with an active lower side: min (x1 - 2)^2 + (x2 - 1)^2 + x3^2 s.t.
// x3 - x1 + 2 x2 = 0 and 9 <= x1^2 + x2^2 <= 20. The nearest point to (2, 1) outside the circle of
// radius 3 is 3 (2, 1)/sqrt 5, where x1 - 2 x2 = 0, so x3 = 0 there and adds nothing:
// x* = (6/sqrt 5, 3/sqrt 5, 0), f* = (3 - sqrt 5)^2.
class EqualityAndLowerSide : public SmallProblem {
 public:
  EqualityAndLowerSide() : SmallProblem({1.0, 0.5, 1.0}, 2, dense_structure(2, 3), {}) {}
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    cl[0] = cu[0] = 0, cl[1] = 9, cu[1] = 20;
  }
  double energy(std::span<const double> x) override {
    return (x[0] - 2) * (x[0] - 2) + (x[1] - 1) * (x[1] - 1) + x[2] * x[2];
  }
  void gradient(std::span<const double> x, std::span<double> g) override {
    g[0] = 2 * (x[0] - 2), g[1] = 2 * (x[1] - 1), g[2] = 2 * x[2];
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = x[2] - x[0] + 2 * x[1];
    c[1] = x[0] * x[0] + x[1] * x[1];
  }
  void jacobian_values(std::span<const double> x, std::span<double> J) override {
    J[0] = -1, J[1] = 2, J[2] = 1, J[3] = 2 * x[0], J[4] = 2 * x[1], J[5] = 0;
  }
};

// k points in space, each on its unit sphere, each minimising c.p with c = (1, -2, 2): every point
// goes to -c/3, f* = -3 k. Sparse Jacobian (three entries a row). With k = 1200 the dense
// constraint gradient (1200 x 3600) is larger than the block AUGLAG gets at once, so this
// exercises the split into several blocks.
class PointsOnSpheres : public Problem {
 public:
  explicit PointsOnSpheres(int k) : k_(k) {
    for (int i = 0; i < k_; ++i)
      for (int d = 0; d < 3; ++d) structure_.push_back({i, 3 * i + d});
  }
  int num_variables() const override { return 3 * k_; }
  int num_constraints() const override { return k_; }
  void start_point(std::span<double> x) const override {
    for (int i = 0; i < k_; ++i) {  // different start for every point, none at the maximum
      x[3 * i] = std::cos(0.01 * i), x[3 * i + 1] = std::sin(0.01 * i), x[3 * i + 2] = 0.5;
    }
  }
  double energy(std::span<const double> x) override {
    double f = 0;
    for (int i = 0; i < k_; ++i) f += x[3 * i] - 2 * x[3 * i + 1] + 2 * x[3 * i + 2];
    return f;
  }
  void gradient(std::span<const double>, std::span<double> g) override {
    for (int i = 0; i < k_; ++i) g[3 * i] = 1, g[3 * i + 1] = -2, g[3 * i + 2] = 2;
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    for (int i = 0; i < k_; ++i)
      c[i] = x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1] + x[3 * i + 2] * x[3 * i + 2] - 1;
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return structure_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    for (size_t t = 0; t < structure_.size(); ++t) v[t] = 2 * x[structure_[t].col];
  }

 private:
  int k_;
  std::vector<SparsityEntry> structure_;
};

// Too big for SLSQP; any evaluation is a test failure (it must refuse before evaluating).
class TooBig : public Problem {
 public:
  int num_variables() const override { return kSlsqpMaxVariables + 1; }
  int num_constraints() const override { return 0; }
  void start_point(std::span<double> x) const override { std::fill(x.begin(), x.end(), 1.0); }
  double energy(std::span<const double>) override { throw std::logic_error("evaluated"); }
  void gradient(std::span<const double>, std::span<double>) override { throw std::logic_error("evaluated"); }
  void constraints(std::span<const double>, std::span<double>) override { throw std::logic_error("evaluated"); }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return none_; }
  void jacobian_values(std::span<const double>, std::span<double>) override { throw std::logic_error("evaluated"); }

 private:
  std::vector<SparsityEntry> none_;
};

// HS39 with hooks on the energy, to make it NaN, throw or take time.
class HookedHS39 : public HS39 {
 public:
  std::function<void(long)> hook;  // called with the evaluation index before each energy
  double energy(std::span<const double> x) override {
    if (hook) hook(calls_);
    ++calls_;
    return nan_after_ >= 0 && calls_ > nan_after_ ? std::nan("") : HS39::energy(x);
  }
  long nan_after_ = -1;  // energy is NaN from evaluation nan_after_ + 1 on

 private:
  long calls_ = 0;
};

double violation_with_bounds(Problem& p, const std::vector<double>& x) {
  const int m = p.num_constraints();
  std::vector<double> c(m), cl(m), cu(m);
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  double v = max_violation(c, cl, cu);
  std::vector<double> lo(x.size()), hi(x.size());
  p.variable_bounds(lo, hi);
  for (size_t i = 0; i < x.size(); ++i) v = std::max({v, lo[i] - x[i], x[i] - hi[i]});
  return v;
}

// The project's default options (tolerance and constraint_tolerance 1e-10). Note: with
// tolerance 1e-12 or tighter, NLopt's L-BFGS ends some AUGLAG subproblems with FAILURE (its line
// search runs into roundoff) and AUGLAG passes that on, although the point it returns is fine.
SolverOptions defaults() { return SolverOptions{}; }

struct NloptBackend {
  const char* name;
  SolveFunction solve;
};
const NloptBackend kNloptBackends[] = {{"nlopt-slsqp", solve_with_nlopt_slsqp}, {"nlopt-auglag", solve_with_nlopt_auglag}};

// With inequality rows or bounds the adapters cannot test optimality themselves (nlopt_solvers.hpp):
// NLopt's own relative tests end the solve, and the tuned defaults (0, for the stage problems,
// which have equalities only) would leave it to the budget; these problems get them set, and AUGLAG
// the L-BFGS inner optimiser (TNEWTON, tuned on the stage problems, ends them with FAILURE here).
SolverOptions options_for(const char* backend, bool nlopt_stopping_tests) {
  SolverOptions o = defaults();
  if (!nlopt_stopping_tests) return o;
  o.extra = {{"ftol_rel", "1e-10"}, {"xtol_rel", "1e-10"}};
  if (std::string(backend) == "nlopt-auglag") o.extra["inner"] = "lbfgs";
  return o;
}

void check_optimum(Problem& p, const std::vector<double>& xstar, double fstar, bool nlopt_stopping_tests = false) {
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    std::vector<IterationRecord> seen;
    const SolverOptions options = options_for(b.name, nlopt_stopping_tests);
    const SolverReport r = b.solve(p, options, [&](const IterationRecord& rec) { seen.push_back(rec); });
    INFO(r.message << ", " << r.iterations << " evaluations");
    CHECK(r.exit == SolverExit::Success);
    REQUIRE(r.x.size() == xstar.size());
    for (size_t i = 0; i < xstar.size(); ++i) CHECK(std::abs(r.x[i] - xstar[i]) <= 1e-6);
    CHECK(std::abs(p.energy(r.x) - fstar) <= 1e-6 * std::max(1.0, std::abs(fstar)));
    CHECK(violation_with_bounds(p, r.x) <= 1e-8);

    // One history record per objective evaluation, handed to the observer as well.
    REQUIRE(!r.history.empty());
    CHECK(r.iterations == static_cast<int>(r.history.size()));
    REQUIRE(seen.size() == r.history.size());
    for (size_t k = 0; k < r.history.size(); ++k) {
      CHECK(r.history[k].iteration == static_cast<int>(k));
      CHECK(seen[k].energy == r.history[k].energy);
      if (k > 0) CHECK(r.history[k].time_s >= r.history[k - 1].time_s);
    }
    CHECK(r.history.back().time_s <= r.wall_time_s);
    // Both methods evaluate the start point first.
    std::vector<double> x0(p.num_variables());
    p.start_point(x0);
    CHECK(r.history.front().energy == p.energy(x0));
    CHECK(r.history.front().max_violation == Approx(violation_with_bounds(p, x0)).epsilon(1e-14));
    CHECK(r.evaluations.total() == 0);  // the caller's job
  }
}

}  // namespace

TEST_CASE("NLopt back-ends find the minimum of a linear function on the unit sphere", "[nlopt]") {
  LinearOnSphere p({1.0, -2.0, 2.0}, {0.5, 0.5, 0.5});
  check_optimum(p, p.x_star, p.f_star);
}

TEST_CASE("NLopt back-ends solve Hock-Schittkowski 6", "[nlopt]") {
  HS6 p;
  check_optimum(p, p.x_star, p.f_star);
}

TEST_CASE("NLopt back-ends solve Hock-Schittkowski 7", "[nlopt]") {
  HS7 p;
  check_optimum(p, p.x_star, p.f_star);
}

TEST_CASE("NLopt back-ends solve Hock-Schittkowski 39", "[nlopt]") {
  HS39 p;
  check_optimum(p, p.x_star, p.f_star);
}

TEST_CASE("NLopt back-ends handle two-sided and one-sided inequality rows and variable bounds", "[nlopt]") {
  RangeAndBound p;
  check_optimum(p, {1.3, 0.7}, 0.58, true);
}

TEST_CASE("NLopt back-ends handle equalities together with an active lower side", "[nlopt]") {
  EqualityAndLowerSide p;
  const double r5 = std::sqrt(5.0);
  check_optimum(p, {6 / r5, 3 / r5, 0.0}, (3 - r5) * (3 - r5), true);
}

TEST_CASE("NLopt AUGLAG solves a sparse problem whose constraint gradient it takes in blocks", "[nlopt]") {
  const int k = 1200;
  PointsOnSpheres p(k);
  const SolverReport r = solve_with_nlopt_auglag(p, defaults(), nullptr);
  INFO(r.message << ", " << r.iterations << " evaluations, " << r.wall_time_s << " s");
  CHECK(r.exit == SolverExit::Success);
  REQUIRE(r.x.size() == 3 * k);
  double worst = 0;
  const double xs[3] = {-1.0 / 3, 2.0 / 3, -2.0 / 3};
  for (int i = 0; i < 3 * k; ++i) worst = std::max(worst, std::abs(r.x[i] - xs[i % 3]));
  CHECK(worst <= 1e-6);
  CHECK(violation_with_bounds(p, r.x) <= 1e-8);
  CHECK(std::abs(p.energy(r.x) + 3.0 * k) <= 1e-6 * 3.0 * k);
}

TEST_CASE("NLopt back-ends count evaluations through a CountingProblem", "[nlopt]") {
  HS39 inner;
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    CountingProblem p(inner);
    const SolverReport r = b.solve(p, defaults(), nullptr);
    CHECK(r.exit == SolverExit::Success);
    // Every objective evaluation is one energy evaluation, and the constraints are evaluated once
    // per point, not once per constraint kind or per history record.
    CHECK(p.counts().energy == r.iterations);
    CHECK(p.counts().constraints <= p.counts().energy);
    CHECK(p.counts().constraints >= 1);
  }
}

TEST_CASE("NLopt SLSQP refuses more than kSlsqpMaxVariables variables without evaluating", "[nlopt]") {
  TooBig p;
  const SolverReport r = solve_with_nlopt_slsqp(p, SolverOptions{}, nullptr);
  CHECK(r.exit == SolverExit::Refused);
  CHECK(r.message.find(std::to_string(kSlsqpMaxVariables)) != std::string::npos);
  CHECK(r.message.find(std::to_string(kSlsqpMaxVariables + 1)) != std::string::npos);
  REQUIRE(r.x.size() == static_cast<size_t>(kSlsqpMaxVariables + 1));
  CHECK(r.x.front() == 1.0);
  CHECK(r.history.empty());
}

TEST_CASE("NLopt back-ends stop on a tiny evaluation budget with IterationLimit", "[nlopt]") {
  HS39 p;
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    SolverOptions o = defaults();
    o.max_iterations = 2;
    const SolverReport r = b.solve(p, o, nullptr);
    INFO(r.message);
    CHECK(r.exit == SolverExit::IterationLimit);
    CHECK(r.message.find("MAXEVAL_REACHED") != std::string::npos);
    CHECK(!r.history.empty());
    // The budget is two evaluations per requested iteration, 4 here. NLopt may overshoot by a few:
    // AUGLAG evaluates f once more after each subproblem, outside the subproblem's budget.
    CHECK(r.iterations <= 4 + 2);
    CHECK(r.x.size() == 4);
  }
}

TEST_CASE("NLopt back-ends stop on the time limit with TimeLimit", "[nlopt]") {
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    HookedHS39 p;
    p.hook = [](long) { std::this_thread::sleep_for(std::chrono::milliseconds(20)); };
    SolverOptions o = defaults();
    o.time_limit_s = 0.1;
    const SolverReport r = b.solve(p, o, nullptr);
    INFO(r.message << ", " << r.iterations << " evaluations");
    CHECK(r.exit == SolverExit::TimeLimit);
    // NLopt's own test, or the adapter's (it also checks the clock at every evaluation).
    CHECK((r.message.find("MAXTIME_REACHED") != std::string::npos ||
           r.message.find("time limit") != std::string::npos));
    CHECK(r.wall_time_s < 1.0);
  }
}

TEST_CASE("NLopt back-ends do not return an infeasible pair of equalities as feasible", "[nlopt]") {
  InconsistentPair p({0.0, 0.0});
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    const SolverReport r = b.solve(p, defaults(), nullptr);
    INFO(r.message << ", exit " << to_string(r.exit) << ", x0 = " << r.x[0]);
    REQUIRE(r.x.size() == 2);
    REQUIRE(std::isfinite(r.x[0]));
    const double v = violation_with_bounds(p, r.x);
    CHECK(v >= 0.5 - 1e-12);  // no point does better than x1 = 1.5
    CHECK(r.history.back().max_violation >= 0.5 - 1e-12);
    if (r.exit == SolverExit::Success) WARN(b.name << " claims success on an infeasible problem: " << r.message);
  }
}

TEST_CASE("NLopt back-ends report a NaN energy as Diverged", "[nlopt]") {
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    HookedHS39 p;
    p.nan_after_ = 3;
    const SolverReport r = b.solve(p, defaults(), nullptr);
    INFO(r.message);
    CHECK(r.exit == SolverExit::Diverged);
    // SLSQP says FORCED_STOP; AUGLAG's L-BFGS ignores the stop flag, fails its line search on the
    // HUGE_VAL it then gets and AUGLAG says FAILURE. Either way the reason is ours, appended.
    CHECK(r.message.rfind("NLopt ", 0) == 0);
    CHECK(r.message.find("energy is NaN at evaluation 3") != std::string::npos);
    CHECK(r.iterations == 4);
    CHECK(std::isnan(r.history.back().energy));
    CHECK(r.x.size() == 4);
  }
}

TEST_CASE("NLopt back-ends turn an exception from the problem into Failure with its text", "[nlopt]") {
  for (const auto& b : kNloptBackends) {
    INFO(b.name);
    HookedHS39 p;
    p.hook = [](long k) {
      if (k == 2) throw std::runtime_error("energy blew up on purpose");
    };
    SolverReport r;
    REQUIRE_NOTHROW(r = b.solve(p, defaults(), nullptr));
    INFO(r.message);
    CHECK(r.exit == SolverExit::Failure);
    CHECK(r.message.find("energy blew up on purpose") != std::string::npos);
    CHECK(r.iterations == 2);
    CHECK(r.x.size() == 4);
  }
}
