// What the peer adapters add to their libraries (issue 17), one test per fix, on small problems:
// AUGLAG leaves a feasible start on a scaled problem, SLSQP's ftol does not stop it while
// infeasible, the AL driver's start penalty and iterates do not depend on the units, and every
// back-end refuses an option it does not know or cannot parse, naming it.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "iss/planar_elastica_problem.hpp"
#include "iss/solvers/augmented_lagrangian.hpp"
#include "iss/solvers/nlopt_solvers.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stages.hpp"

using namespace iss;

namespace {

double violation_of(Problem& p, const std::vector<double>& x) {
  const int m = p.num_constraints();
  std::vector<double> c(m), cl(m), cu(m);
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return max_violation(c, cl, cu);
}

// Strand 1 of the case study (6 m on a 3.9 m span, 150 x 6 mm), optionally in millimetres with E in
// MPa: every length x 1000, every energy x 1000 (studies/stress/README.md).
StrandSpec strand(bool millimetres) {
  StrandSpec s;
  s.id = "1";
  s.start = Vec3(-1.95, 0, 0), s.end = Vec3(1.95, 0, 0), s.length = 6.0;
  s.edges = 12;
  if (millimetres) {
    s.start *= 1000, s.end *= 1000, s.length *= 1000;
    s.material.width *= 1000, s.material.thickness *= 1000, s.material.youngs_modulus *= 1e-6;
  }
  return s;
}

// Its stage I as the planar elastica, from the polygon arch (feasible: every edge at rest length).
struct PlanarStrand {
  StrandSpec spec;
  BishopRod rod;
  PlanarElasticaProblem problem;
  explicit PlanarStrand(bool millimetres)
      : spec(strand(millimetres)), rod(make_rod(spec)), problem(spec, rod, elastica_start(spec, rod)) {}
};

// min 1e6 + (x0^2 + x1^2) / 2  s.t.  x1^3 + x1 - 2 = 0, from (0.5, 0): the solution is (0, 1). The
// constant makes every relative change of the energy tiny (<= 1e-6) while the nonlinear constraint
// takes several SQP iterations to meet, so a relative ftol of 1e-3 holds from the first step on.
class FlatEnergyCubicConstraint final : public Problem {
 public:
  int num_variables() const override { return 2; }
  int num_constraints() const override { return 1; }
  void start_point(std::span<double> x) const override { x[0] = 0.5, x[1] = 0.0; }
  double energy(std::span<const double> x) override { return 1e6 + 0.5 * (x[0] * x[0] + x[1] * x[1]); }
  void gradient(std::span<const double> x, std::span<double> g) override { g[0] = x[0], g[1] = x[1]; }
  void constraints(std::span<const double> x, std::span<double> c) override { c[0] = x[1] * x[1] * x[1] + x[1] - 2; }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return s_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override { v[0] = 3 * x[1] * x[1] + 1; }

 private:
  std::vector<SparsityEntry> s_{{0, 1}};
};

}  // namespace

TEST_CASE("nlopt-auglag on a scaled problem moves off its feasible start", "[peers][nlopt]") {
  // NLopt's AUGLAG starts a feasible start with rho = 10 (auglag.c); in the strand's own numbers (J, m)
  // that penalty is nothing against the bending energy, the first subproblem collapsed edges and
  // NLopt handed back the start point. In the problem's unit-free scales it is a penalty.
  PlanarStrand s(false);
  std::vector<double> x0(s.problem.num_variables());
  s.problem.start_point(x0);
  REQUIRE(violation_of(s.problem, x0) < 1e-12);
  SolverOptions o;
  o.constraint_tolerance = 1e-9;
  o.max_iterations = 50000;
  o.time_limit_s = 30;
  const SolverReport r = solve_with_nlopt_auglag(s.problem, o, nullptr);
  INFO(r.message);
  REQUIRE(r.x.size() == x0.size());
  CHECK(r.x != x0);
  CHECK(r.message.find("unit-free scales") != std::string::npos);
  // It went downhill and stayed (nearly) on the constraints.
  CHECK(s.problem.energy(r.x) < s.problem.energy(x0) - 1e-3 * std::abs(s.problem.energy(x0)));
  CHECK(violation_of(s.problem, r.x) < 1e-6 * s.spec.length);
}

TEST_CASE("nlopt-slsqp is not stopped by ftol_rel while its iterate violates the constraints", "[peers][nlopt]") {
  FlatEnergyCubicConstraint p;
  SolverOptions o;
  o.constraint_tolerance = 1e-9;
  o.extra["ftol_rel"] = "1e-3";  // met by every step, feasible or not
  const SolverReport r = solve_with_nlopt_slsqp(p, o, nullptr);
  INFO(r.message);
  REQUIRE(r.x.size() == 2);
  CHECK(violation_of(p, r.x) <= 1e-9);
  CHECK(std::abs(r.x[1] - 1.0) < 1e-6);
  CHECK(r.exit == SolverExit::Success);
}

TEST_CASE("the AL driver's start penalty and iterates are the same in metres and in millimetres", "[peers][auglag]") {
  for (const char* name : {"gsl-al", "ceres-al"}) {
    INFO(name);
    PlanarStrand m(false), mm(true);
    SolverOptions o;
    o.constraint_tolerance = 1e-9;
    // A few outer iterations of a few inner ones: long runs of the inner quasi-Newton methods on this
    // ill-conditioned problem amplify the rounding in which the two unit systems differ.
    o.max_iterations = 3;
    o.extra["inner_max_iterations"] = "10";
    const auto* b = find_solver(name);
    REQUIRE(b);
    const SolverReport a = b->solve(m.problem, o, nullptr);
    const SolverReport c = b->solve(mm.problem, o, nullptr);
    INFO(a.message);
    INFO(c.message);
    // The message gives the start penalty, its rule and its cap: the same numbers in both.
    const auto penalty = [](const std::string& msg) { return msg.substr(msg.find(", rho "), 60); };
    CHECK(penalty(a.message) == penalty(c.message));
    REQUIRE(a.history.size() == c.history.size());
    REQUIRE(a.history.size() >= 2);
    for (size_t k = 0; k < a.history.size(); ++k) {
      CHECK(c.history[k].energy == Approx(1e3 * a.history[k].energy).epsilon(1e-9));
      CHECK(c.history[k].max_violation == Approx(1e3 * a.history[k].max_violation).epsilon(1e-5).margin(1e-9));
    }
    for (size_t i = 0; i < a.x.size(); ++i) CHECK(c.x[i] == Approx(1e3 * a.x[i]).epsilon(1e-8).margin(1e-6));
  }
}

TEST_CASE("every peer back-end refuses unknown and malformed options, naming them", "[peers][options]") {
  FlatEnergyCubicConstraint p;
  std::vector<double> x0(2);
  p.start_point(x0);
  struct Bad {
    const char* backend;
    const char* key;
    const char* value;
  };
  const Bad cases[] = {
      {"nlopt-slsqp", "no_such_option", "1"},     {"nlopt-slsqp", "ftol_rel", "abc"},
      {"nlopt-slsqp", "ftol_rel", "-1"},          {"nlopt-slsqp", "scaled", "maybe"},
      {"nlopt-auglag", "no_such_option", "1"},    {"nlopt-auglag", "inner", "bfgs"},
      {"nlopt-auglag", "inner_vector_storage", "2.5"},
      {"gsl-al", "no_such_option", "1"},          {"gsl-al", "rho0", "-1"},
      {"gsl-al", "rho_growth", "1"},              {"gsl-al", "linear_solver", "dense_qr"},  // Ceres only
      {"ceres-al", "no_such_option", "1"},        {"ceres-al", "linear_solver", "magic"},
      {"ceres-al", "trust_region", ""},           {"ceres-penalty", "rho_max", "1e400"},
      {"ipopt-lbfgs", "no_such_ipopt_option", "1"}, {"ipopt-lbfgs", "limited_memory_max_history", "0"},
      {"ipopt-lbfgs", "mu_strategy", "sideways"}, {"ipopt-exact", "nlp_scaling_method", "metres"},
  };
  for (const auto& c : cases) {
    INFO(c.backend << ": " << c.key << " = '" << c.value << "'");
    const auto* b = find_solver(c.backend);
    REQUIRE(b);
    SolverOptions o;
    o.extra[c.key] = c.value;
    const SolverReport r = b->solve(p, o, nullptr);
    INFO(r.message);
    CHECK(r.exit == SolverExit::Refused);
    CHECK(r.message.find(c.key) != std::string::npos);
    CHECK(r.x == x0);
    CHECK(r.history.empty());
  }
}

TEST_CASE("the options structs read their documented defaults and validate them", "[peers][options]") {
  std::string error;
  const SolverOptions none;
  const auto s = NloptSlsqpOptions::FromSolverOptions(none, &error);
  CHECK(error.empty());
  CHECK(s.IsValid(&error));
  const auto a = NloptAuglagOptions::FromSolverOptions(none, &error);
  CHECK(error.empty());
  CHECK(a.IsValid(&error));
  NloptAuglagOptions no_inner_stop = a;
  no_inner_stop.inner_ftol_rel = no_inner_stop.inner_xtol_rel = 0;
  CHECK_FALSE(no_inner_stop.IsValid(&error));
  CHECK(error.find("inner") != std::string::npos);
  const auto al = AugmentedLagrangianOptions::FromSolverOptions(none, "gsl-al", false, &error);
  CHECK(error.empty());
  CHECK(al.IsValid(&error));
  AugmentedLagrangianOptions inverted = al;
  inverted.rho0 = 10, inverted.rho_max = 1;
  CHECK_FALSE(inverted.IsValid(&error));
  SolverOptions given;
  given.extra = {{"inner", "var2"}, {"ftol_rel", "0"}};
  const auto g = NloptAuglagOptions::FromSolverOptions(given, &error);
  CHECK(error.empty());
  CHECK(g.inner == NloptInner::Var2);
  CHECK(g.ftol_rel == 0.0);
}
