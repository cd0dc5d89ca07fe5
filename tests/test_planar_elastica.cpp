// The planar elastica (stage I in in-plane coordinates) is the Bishop stage I restricted to the
// strand's plane: same energy and constraints at the same shape, derivatives checked against
// finite differences, and the same minimum.
#include <catch2/catch.hpp>

#include <random>

#include "case_study.hpp"
#include "fd.hpp"
#include "iss/pipeline.hpp"
#include "iss/planar_elastica_problem.hpp"
#include "iss/solvers/newton_solver.hpp"
#include "iss/stages.hpp"
#include "iss/verdict.hpp"

using namespace iss;
using namespace iss::test;

TEST_CASE("planar elastica: energy and constraints equal the Bishop stage I at the same planar shape",
          "[planar]") {
  const Scene sc = case_study_scene();
  for (int s = 0; s < 3; ++s) {
    const auto& spec = sc.strands[s];
    const BishopRod rod = make_rod(spec);
    const auto q0 = elastica_start(spec, rod);
    PlanarElasticaProblem pp(spec, rod, q0);
    REQUIRE(pp.num_variables() == 2 * (spec.edges - 1));
    REQUIRE(pp.num_constraints() == spec.edges);
    const auto x = near_start(pp, 3 + s, 0.02);
    const auto q = pp.bishop_point(x);
    StageProblem bp = make_stage(StageKind::Elastica, sc, {s}, {q0}, {q});
    std::vector<double> xb(bp.num_variables());
    bp.start_point(xb);
    INFO("strand " << spec.id);
    CHECK(pp.energy(x) == Approx(bp.energy(xb)).epsilon(1e-12));
    // The Bishop stage's rows: n edge lengths, then two plane rows and the end-frame row, which a
    // planar shape with theta = 0 satisfies to rounding.
    std::vector<double> cp(pp.num_constraints()), cb(bp.num_constraints());
    pp.constraints(x, cp);
    bp.constraints(xb, cb);
    REQUIRE(cb.size() == cp.size() + 3);
    for (size_t j = 0; j < cp.size(); ++j) CHECK(cp[j] == Approx(cb[j]).margin(1e-14));
    for (size_t j = cp.size(); j < cb.size(); ++j) CHECK(std::abs(cb[j]) < 1e-13);
  }
}

TEST_CASE("planar elastica: gradient, Jacobian, Hessian and residual Jacobian match finite differences",
          "[planar]") {
  const Scene sc = case_study_scene();
  const auto& spec = sc.strands[1];
  const BishopRod rod = make_rod(spec);
  PlanarElasticaProblem p(spec, rod, elastica_start(spec, rod));
  const int n = p.num_variables(), m = p.num_constraints();
  const auto x = near_start(p, 11, 0.05);
  auto dense = [&](const std::vector<SparsityEntry>& s, const std::vector<double>& v, int rows) {
    std::vector<double> D(static_cast<size_t>(rows) * n, 0.0);
    for (size_t e = 0; e < s.size(); ++e) D[static_cast<size_t>(s[e].row) * n + s[e].col] += v[e];
    return D;
  };
  // Gradient of f (h scaled to the size of the variables, metres).
  std::vector<double> g(n);
  p.gradient(x, g);
  CHECK(fd_relative_error([&](std::span<const double> y, std::span<double> out) { out[0] = p.energy(y); }, x, 1, g,
                          1e-7) < 1e-6);
  // Constraint Jacobian.
  std::vector<double> jv(p.jacobian_structure().size());
  p.jacobian_values(x, jv);
  CHECK(fd_relative_error([&](std::span<const double> y, std::span<double> out) { p.constraints(y, out); }, x, m,
                          dense(p.jacobian_structure(), jv, m)) < 1e-7);
  // Hessian of the Lagrangian with arbitrary weights, against differences of its gradient.
  std::vector<double> lambda(m);
  for (int k = 0; k < m; ++k) lambda[k] = 0.3 + 0.1 * k;
  const double w = 0.7;
  std::vector<double> hv(p.hessian_structure().size());
  p.hessian_values(x, w, lambda, hv);
  std::vector<double> H(static_cast<size_t>(n) * n, 0.0);
  for (size_t e = 0; e < hv.size(); ++e) {
    const auto [r, c] = p.hessian_structure()[e];
    REQUIRE(r >= c);
    H[static_cast<size_t>(r) * n + c] += hv[e];
    if (r != c) H[static_cast<size_t>(c) * n + r] += hv[e];
  }
  auto lagrangian_gradient = [&](std::span<const double> y, std::span<double> out) {
    std::vector<double> gy(n), jy(p.jacobian_structure().size());
    p.gradient(y, gy);
    p.jacobian_values(y, jy);
    for (int i = 0; i < n; ++i) out[i] = w * gy[i];
    for (size_t e = 0; e < jy.size(); ++e)
      out[p.jacobian_structure()[e].col] += lambda[p.jacobian_structure()[e].row] * jy[e];
  };
  CHECK(fd_relative_error(lagrangian_gradient, x, n, H, 1e-7) < 1e-6);
  // Least-squares form: 1/2 |r|^2 is the energy, and the residual Jacobian matches differences.
  std::vector<double> r(p.num_energy_residuals());
  p.energy_residuals(x, r);
  double half = 0;
  for (double ri : r) half += 0.5 * ri * ri;
  CHECK(half == Approx(p.energy(x)).epsilon(1e-13));
  std::vector<double> rv(p.energy_residual_jacobian_structure().size());
  p.energy_residual_jacobian_values(x, rv);
  CHECK(fd_relative_error([&](std::span<const double> y, std::span<double> out) { p.energy_residuals(y, out); }, x,
                          p.num_energy_residuals(), dense(p.energy_residual_jacobian_structure(), rv,
                                                          p.num_energy_residuals()), 1e-7) < 1e-6);
}

TEST_CASE("planar elastica: the Hessian is banded (three vertices per term)", "[planar]") {
  const Scene sc = case_study_scene();
  const auto& spec = sc.strands[0];
  const BishopRod rod = make_rod(spec);
  PlanarElasticaProblem p(spec, rod, elastica_start(spec, rod));
  for (const auto& e : p.hessian_structure()) CHECK(e.row - e.col <= 5);  // 2 coordinates x 3 vertices - 1
}

TEST_CASE("planar elastica: newton reaches the Bishop stage I minimum, and the verdict holds in 3D", "[planar]") {
  const Scene sc = case_study_scene();
  for (int s = 0; s < 3; ++s) {
    const auto& spec = sc.strands[s];
    const BishopRod rod = make_rod(spec);
    const auto q0 = elastica_start(spec, rod);
    PlanarElasticaProblem pp(spec, rod, q0);
    SolverOptions o;
    const SolverReport rp = solve_with_newton(pp, o, {});
    INFO("strand " << spec.id << ": " << rp.message);
    REQUIRE(rp.exit == SolverExit::Success);
    // The 3D stage from the same start, solved in the reference frame by the same back-end.
    PipelineOptions po;
    po.last_stage = StageKind::Elastica;
    po.frame = Frame::Reference;
    Scene one = sc;
    one.strands = {spec};
    one.crossings.clear();
    const auto full = run_pipeline(one, "newton", solve_with_newton, po);
    REQUIRE(full.stages.at(0).status == StageStatus::Converged);
    CHECK(pp.energy(rp.x) == Approx(full.stages[0].energy.total()).epsilon(1e-10));
    // The planar point, mapped back, passes the verdict of the Bishop stage I.
    const auto q = pp.bishop_point(rp.x);
    StageProblem bp = make_stage(StageKind::Elastica, sc, {s}, {q0}, {q});
    CHECK(assess_start(bp, spec.edges).converged());
  }
}

TEST_CASE("planar elastica: its scales make metres and millimetres the same numbers", "[planar]") {
  Scene sc = case_study_scene();
  const auto& spec_m = sc.strands[2];
  StrandSpec spec_mm = spec_m;
  spec_mm.start *= 1000, spec_mm.end *= 1000, spec_mm.length *= 1000;
  spec_mm.material.width *= 1000, spec_mm.material.thickness *= 1000, spec_mm.material.youngs_modulus *= 1e-6;
  const BishopRod rod_m = make_rod(spec_m), rod_mm = make_rod(spec_mm);
  PlanarElasticaProblem pm(spec_m, rod_m, elastica_start(spec_m, rod_m));
  PlanarElasticaProblem pmm(spec_mm, rod_mm, elastica_start(spec_mm, rod_mm));
  auto sm = ScaledProblem::from_suggestion(pm);
  auto smm = ScaledProblem::from_suggestion(pmm);
  REQUIRE(sm);
  REQUIRE(smm);
  std::vector<double> xm(pm.num_variables()), xmm(pmm.num_variables());
  sm->start_point(xm);
  smm->start_point(xmm);
  for (size_t i = 0; i < xm.size(); ++i) CHECK(xm[i] == Approx(xmm[i]).epsilon(1e-12).margin(1e-14));
  CHECK(sm->energy(xm) == Approx(smm->energy(xmm)).epsilon(1e-11));
}
