// The Ipopt back-end on small problems with known answers, in both Hessian modes, and on the ways
// a solve can end: iteration limit, wall-clock limit, infeasibility, bad options, a throwing problem.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "iss/problem.hpp"
#include "iss/solvers/ipopt_solver.hpp"
#include "problems.hpp"

namespace {

using iss::Problem;
using iss::SolverExit;
using iss::SolverOptions;
using iss::SolverReport;
using iss::SparsityEntry;
using std::span;
using namespace iss::test;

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

// The five-variable sphere of these tests: c = (1, -2, 3, 0.5, -1).
LinearOnSphere sphere5() { return LinearOnSphere({1.0, -2.0, 3.0, 0.5, -1.0}, {-0.5, 0.5, -0.5, 0.0, 0.5}); }

double max_violation_at(Problem& p, const std::vector<double>& x) { return constraint_violation(p, x); }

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

TEST_CASE("ipopt solves equality-constrained problems with known optima in both modes", "[ipopt]") {
  const bool exact = GENERATE(true, false);
  CAPTURE(exact);

  SECTION("linear objective on the unit sphere") {
    LinearOnSphere p = sphere5();
    const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, exact);
    REQUIRE(r.exit == SolverExit::Success);
    CHECK(r.message == "Optimal Solution Found.");
    REQUIRE(r.x.size() == 5);
    for (int i = 0; i < 5; ++i) CHECK(r.x[i] == Approx(p.x_star[i]).margin(1e-8));
    CHECK(p.energy(r.x) == Approx(p.f_star).margin(1e-8));
    CHECK(max_violation_at(p, r.x) <= 1e-8);
  }

  SECTION("Hock-Schittkowski 39") {
    HS39 p;
    const SolverReport r = iss::solve_with_ipopt(p, tight(), {}, exact);
    REQUIRE(r.exit == SolverExit::Success);
    REQUIRE(r.x.size() == 4);
    for (int i = 0; i < 4; ++i) CHECK(r.x[i] == Approx(p.x_star[i]).margin(1e-8));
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
  for (int i = 0; i < 4; ++i) {
    CHECK(r.x[i] == Approx(p.x_star[i]).margin(1e-6));
    CHECK(r.x[i] >= 1.0);
    CHECK(r.x[i] <= 5.0);
  }
  CHECK(r.x[0] == Approx(1.0).margin(1e-8));  // the active lower bound
  CHECK(p.energy(r.x) == Approx(p.f_star).margin(1e-6));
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
  InconsistentPair p({0.3, -0.4});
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
