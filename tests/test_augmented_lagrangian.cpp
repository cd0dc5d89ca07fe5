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

#include "backends.hpp"
#include "iss/problem.hpp"
#include "iss/solvers/augmented_lagrangian.hpp"
#include "problems.hpp"

namespace {

using iss::Problem;
using iss::SolverExit;
using iss::SolverOptions;
using iss::SolverReport;
using iss::SparsityEntry;
using namespace iss::test;

double violation(Problem& p, const std::vector<double>& x) { return constraint_violation(p, x); }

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

struct AugLagBackend {
  const char* name;
  SolverReport (*solve)(Problem&, const SolverOptions&, const iss::IterationObserver&);
};
#if ISS_WITH_CERES
const AugLagBackend kCeresAl{"ceres-al", iss::solve_with_ceres_al};
const AugLagBackend kCeresPenalty{"ceres-penalty", iss::solve_with_ceres_penalty};
#endif
#if ISS_WITH_GSL
const AugLagBackend kGslAl{"gsl-al", iss::solve_with_gsl_al};
#endif
// The back-ends of this build.
const std::vector<AugLagBackend> kAll = {
#if ISS_WITH_CERES
    kCeresAl, kCeresPenalty,
#endif
#if ISS_WITH_GSL
    kGslAl,
#endif
};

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
void expect_optimum(P& problem, const AugLagBackend& b) {
  int calls = 0;
  const SolverReport r = b.solve(problem, tight_options(), [&](const iss::IterationRecord&) { ++calls; });
  INFO(b.name << ": " << r.message);
  if (std::string(b.name) == "ceres-al") CHECK(r.exit == SolverExit::Success);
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
  for (const AugLagBackend& b : kAll) {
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
  for (const AugLagBackend& b : kAll) {
    SECTION(b.name) {
      SphereProjection p(kA5, kX5, v);
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("augmented Lagrangian back-ends solve sparse rows: points on circles", "[auglag]") {
  const std::vector<double> a{1.3, 0.4, -0.2, 0.9, 0.05, -0.8, -1.1, -0.6};
  const std::vector<double> x0{1, 0, 0, 1, 0.5, -0.5, -1.2, 0.1};
  for (const AugLagBackend& b : kAll) {
    SECTION(b.name) {
      CirclePairs p(a, x0);
      expect_optimum(p, b);
    }
  }
}

TEST_CASE("augmented Lagrangian back-ends solve two coupled constraints", "[auglag]") {
  const std::vector<double> a{0.8, -0.3, 0.6, 0.1};
  const std::vector<double> x0{0.2, 0.2, 0.2, 0.2};
  for (const AugLagBackend& b : kAll) {
    SECTION(b.name) {
      SpherePlane p(a, x0, 0.5);
      // The closed form is feasible and stationary (checked here, so the expected point is right).
      const auto xs = p.optimum();
      CHECK(violation(p, xs) <= 1e-14);
      expect_optimum(p, b);
    }
  }
}

#if ISS_WITH_GSL
TEST_CASE("gsl-al minimises a non-least-squares energy", "[auglag]") {
  LinearOnCircle p;
  const SolverReport r = iss::solve_with_gsl_al(p, tight_options(), nullptr);
  INFO(r.message);
  CHECK(success_or_stall(r));
  CHECK(r.x[0] == Approx(-1.0).margin(1e-7));
  CHECK(r.x[1] == Approx(-1.0).margin(1e-7));
  CHECK(violation(p, r.x) <= 1e-9);
  check_history(r);
}
#endif

#if ISS_WITH_CERES
TEST_CASE("the Ceres back-ends refuse an energy without a least-squares form", "[auglag]") {
  LinearOnCircle p;
  for (const AugLagBackend& b : {kCeresAl, kCeresPenalty}) {
    const SolverReport rc = b.solve(p, tight_options(), nullptr);
    INFO(b.name << ": " << rc.message);
    CHECK(rc.exit == SolverExit::Refused);
    CHECK(rc.message.find("least-squares") != std::string::npos);
    CHECK(rc.x == std::vector<double>{1.2, -0.3});
    CHECK(rc.history.empty());
  }
}
#endif

TEST_CASE("augmented Lagrangian back-ends refuse inequality rows and variable bounds", "[auglag]") {
  SphereProjection::Variant ineq;
  ineq.inequality = true;
  SphereProjection::Variant bounded;
  bounded.bounded = true;
  for (const AugLagBackend& b : kAll) {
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
  for (const AugLagBackend& b : kAll) {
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
  for (const AugLagBackend& b : kAll) {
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

#if ISS_WITH_GSL
TEST_CASE("a NaN energy gives Diverged, not an exception", "[auglag]") {
  LinearOnCircle p(true);
  SolverReport r;
  REQUIRE_NOTHROW(r = iss::solve_with_gsl_al(p, tight_options(), nullptr));
  CHECK(r.exit == SolverExit::Diverged);
  CHECK(r.x.size() == 2);
}
#endif

#if ISS_WITH_CERES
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
  for (const AugLagBackend& b : {kCeresAl, kCeresPenalty}) {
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

#endif  // ISS_WITH_CERES

TEST_CASE("a feasible start takes the curvature-balanced initial penalty and still converges", "[auglag]") {
  const std::vector<double> feasible{0.0, 0.6, 0.0, 0.8, 0.0};  // on the unit sphere
  std::vector<AugLagBackend> al;  // the augmented Lagrangians (not the penalty method)
#if ISS_WITH_CERES
  al.push_back(kCeresAl);
#endif
#if ISS_WITH_GSL
  al.push_back(kGslAl);
#endif
  for (const AugLagBackend& b : al) {
    SphereProjection p(kA5, feasible, {});
    SolverOptions o = tight_options();
    o.extra["rho0"] = "0";  // the start rule (gsl-al's tuned default starts at a given rho0)
    const SolverReport r = b.solve(p, o, nullptr);
    INFO(b.name << ": " << r.message);
    CHECK(r.message.find("curvature balance") != std::string::npos);
    CHECK(success_or_stall(r));
    CHECK(max_abs_diff(r.x, p.optimum()) <= 1e-7);
    CHECK(violation(p, r.x) <= 1e-9);
  }
}

// The shared Hock-Schittkowski problems (problems.hpp) that fit these back-ends: equality rows only,
// and for the Ceres ones a least-squares energy (HS6 offers one).
template <class P>
void expect_hock_schittkowski(P& p, const AugLagBackend& b) {
  // The driver's own start rule: the tuned start penalties (gsl-al's rho0 = 1) were chosen on rod
  // stages in their unit-free numbers, not on these problems (on HS39 rho0 = 1 stalls at 1.2e-9).
  SolverOptions o = tight_options();
  o.extra["rho0"] = "0";
  const SolverReport r = b.solve(p, o, nullptr);
  INFO(b.name << ": " << iss::to_string(r.exit) << ", " << r.message);
  if (std::string(b.name) == "ceres-al") CHECK(r.exit == SolverExit::Success);
  else CHECK(success_or_stall(r));
  CHECK(max_abs_diff(r.x, p.x_star) <= 1e-6);
  CHECK(violation(p, r.x) <= 1e-9);
  check_history(r);
}

TEST_CASE("augmented Lagrangian back-ends solve Hock-Schittkowski 6", "[auglag]") {
  for (const AugLagBackend& b : kAll) {
    SECTION(b.name) {
      HS6 p;
      expect_hock_schittkowski(p, b);
    }
  }
}

#if ISS_WITH_GSL
TEST_CASE("gsl-al solves Hock-Schittkowski 7 and 39, whose energies have no least-squares form", "[auglag]") {
  SECTION("HS7") {
    HS7 p;
    expect_hock_schittkowski(p, kGslAl);
  }
  SECTION("HS39") {
    HS39 p;
    expect_hock_schittkowski(p, kGslAl);
  }
}
#endif
