// The verdict's stationarity measure (docs/verdict.md): it certifies solutions at every resolution,
// from 21 to 20 000 edges, and refuses every point moved off one along the constraints by an energy
// of 1e-9 E ... 1e-6 E; newton converges by it at those resolutions, to the right energies.
#include <catch2/catch.hpp>

#include <cmath>

#include "case_study.hpp"
#include "offset_points.hpp"
#include "iss/edge_stage_problem.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/verdict.hpp"

using namespace iss;
using namespace iss::test;

namespace {

// The largest strand solved here. The sanitizer suite stops at 2000 edges: a 20 000-edge strand runs
// the same code as a 2000-edge one, and under the sanitizers its solves take most of the suite's time.
#ifdef ISS_UNDER_SANITIZERS
constexpr int kLargestStrand = 2000;
#else
constexpr int kLargestStrand = 20000;
#endif

// Strand 1 of the case study (6 m over a 3.9 m span, 45 degrees of end twist) alone.
Scene single_strand(int edges) {
  Scene sc = case_study_scene("1>2>3", Vec3(0.10, 0.05, 2.00), edges);
  sc.strands.resize(1);
  sc.crossings.clear();
  return sc;
}

// Stages I and II by newton, nested from 64 edges where the strand is longer (the way
// `iss solve --nested 64` runs them).
PipelineResult solve_strand(int edges, double tolerance = SolverOptions{}.tolerance) {
  PipelineOptions po;
  po.solver.tolerance = tolerance;
  po.last_stage = StageKind::Twisted;
  po.frame = hessian_frame(single_strand(edges));
  const auto* newton = find_solver("newton");
  return run_nested_pipeline(single_strand(edges), newton->name, newton->solve, po, 64);
}

StrandGeometry geometry_of(const StrandResult& s) {
  StrandGeometry g;
  g.vertices = s.vertices;
  g.directors = s.directors;
  g.rest_edge_length = s.rest_edge_length;
  g.stiffness = s.stiffness;
  return g;
}

// A stage of a solved single strand rebuilt at its solution, as assess_stage rebuilds it: the Bishop
// stage and the parametrisation with Hessians that the verdict measures in, its start the solution.
struct Rebuilt {
  StageProblem bishop;
  std::unique_ptr<Problem> measured;
  std::vector<double> x;  // the solution in `measured`
};
Rebuilt rebuild(const Scene& sc, const PipelineResult& r, int stage) {
  const std::vector<StrandGeometry> shape{geometry_of(r.stages[stage].strands[0])};
  const std::vector<StrandGeometry> clamps{geometry_of(r.stages[0].strands[0])};  // stage II clamps to stage I
  const auto q = dofs_from_geometry(sc, shape);
  const auto fixed = dofs_from_geometry(sc, clamps);
  Rebuilt b{make_stage(stage == 0 ? StageKind::Elastica : StageKind::Twisted, sc, {0}, fixed, q), nullptr, {}};
  if (hessian_frame(sc) == Frame::Edges) b.measured = std::make_unique<EdgeStageProblem>(b.bishop);
  else b.measured = std::make_unique<ReferenceStageProblem>(b.bishop);
  b.x.resize(b.measured->num_variables());
  b.measured->start_point(b.x);
  return b;
}

}  // namespace

TEST_CASE("stationarity: the measure of a point moved off a minimum is the energy that costs", "[verdict][stationarity]") {
  // At 21 edges, where the old relative KKT test also works: the measure of an offset point is its
  // energy rise over E, to within the offset's own tolerance (a few per cent) and its cubic terms.
  // The solution is converged far below the offsets (a measure M0 adds ~2 sqrt(M0 rise) to theirs).
  const Scene sc = single_strand(21);
  const auto r = solve_strand(21, 1e-20);
  for (int stage : {0, 1}) {
    REQUIRE(r.stages[stage].status == StageStatus::Converged);
    auto b = rebuild(sc, r, stage);
    for (bool smooth : {true, false})
      for (double rise : {1e-9, 1e-7, 1e-5}) {
        INFO("stage " << stage + 1 << (smooth ? " smooth" : " white") << " rise " << rise);
        const auto v = tangent_direction(*b.measured, b.x, trial_direction(b.measured->num_variables(), 5, smooth));
        const auto xo = offset_by_energy(*b.measured, b.x, v, rise);
        const double actual = (b.measured->energy(xo) - b.measured->energy(b.x)) / b.measured->energy(b.x);
        const auto s = newton_stationarity(*b.measured, xo);
        REQUIRE(s.computed);
        CHECK(s.measure == Approx(actual).epsilon(0.05));
      }
  }
}

// Item 2 of issue 15: solutions at 21 ... 20 000 edges are certified, and every point moved off them
// along the constraints by 1e-9 E ... 1e-6 E (long waves and white noise alike) is refused, in every
// stage that runs there. Long strands are where the relative KKT residual could not tell the two.
TEST_CASE("stationarity: solutions are certified and offset points refused at 21 ... 20 000 edges",
          "[verdict][stationarity][scale]") {
  const int edges = GENERATE(filter([](int e) { return e <= kLargestStrand; }, values({21, 168, 2000, 20000})));
  const Scene sc = single_strand(edges);
  const auto r = solve_strand(edges);
  const VerdictTolerances tol;
  for (int stage : {0, 1}) {
    INFO(edges << " edges, stage " << stage + 1 << ": " << r.stages[stage].solver_message.substr(0, 300));
    // Certified by the pipeline's verdict, from the geometry, and by a rebuild of it.
    CHECK(r.stages[stage].status == StageStatus::Converged);
    auto b = rebuild(sc, r, stage);
    const auto s = newton_stationarity(*b.measured, b.x);
    REQUIRE(s.computed);
    CHECK(s.minimum);
    CHECK(s.measure <= tol.stationarity);
    // Its floor is far below the tolerance: the measure can certify this resolution.
    CHECK(s.floor <= 1e-3 * tol.stationarity);
    for (bool smooth : {true, false})
      for (double rise : {1e-9, 1e-8, 1e-7, 1e-6}) {
        INFO((smooth ? "smooth" : "white") << " offset, energy rise " << rise);
        const auto v = tangent_direction(*b.measured, b.x, trial_direction(b.measured->num_variables(), 3, smooth));
        const auto xo = offset_by_energy(*b.measured, b.x, v, rise);
        const double actual = (b.measured->energy(xo) - b.measured->energy(b.x)) / b.measured->energy(b.x);
        REQUIRE(actual >= 0.9 * rise);
        const auto so = newton_stationarity(*b.measured, xo);
        CHECK_FALSE(so.measure <= tol.stationarity);
      }
  }
}

// Item 3 of issue 15: newton converges by the verdict on the single strand at 200, 2000 and 20 000
// edges, stages I and II, and stage I's energy is the elliptic-integral energy plus the discrete
// O(1/n^2) error: E(n) = E_inf + C / n^2 to 1e-8 relative, C fitted at 200 edges (the next term,
// O(1/n^4), is below 1e-10 relative there).
TEST_CASE("newton converges on one strand at 200, 2000 and 20 000 edges, at the elliptic-integral energy",
          "[newton][stationarity][scale]") {
  const Scene sc = single_strand(200);
  const auto& s = sc.strands[0];
  const double E_inf = continuum_elastica_energy(rectangular_section(s.material).B2, s.length, s.span());
  const auto r200 = solve_strand(200);
  REQUIRE(r200.stages[0].status == StageStatus::Converged);
  const double C = (r200.stages[0].energy.total() - E_inf) * 200.0 * 200.0;
  for (int edges : {2000, 20000}) {
    if (edges > kLargestStrand) continue;
    const auto r = solve_strand(edges);
    for (const auto& st : r.stages) {
      INFO(edges << " edges, " << to_string(st.kind) << ": " << st.solver_message.substr(0, 400));
      CHECK(st.status == StageStatus::Converged);
    }
    const double expected = E_inf + C / (static_cast<double>(edges) * edges);
    CHECK(r.stages[0].energy.total() == Approx(expected).epsilon(1e-8));
  }
}
