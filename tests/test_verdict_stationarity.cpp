// The verdict's stationarity measure (docs/verdict.md): certifies solutions at every resolution and
// refuses points moved off them by a small energy.
#include <catch2/catch.hpp>

#include <cstdio>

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

Scene single_strand(int edges) {
  Scene sc = case_study_scene("1>2>3", Vec3(0.10, 0.05, 2.00), edges);
  sc.strands.resize(1);
  sc.crossings.clear();
  return sc;
}

}  // namespace

TEST_CASE("experiment: stationarity measure at solutions and offset points", "[.exp]") {
  for (int edges : {21, 168, 2000, 20000}) {
    Scene sc = single_strand(edges);
    PipelineOptions po;
    po.frame = Frame::Edges;
    po.last_stage = StageKind::Twisted;
    po.solver.max_iterations = 200;
    const auto r = run_pipeline(sc, "newton", find_solver("newton")->solve, po);
    // Rebuild stage I at its solution and measure.
    std::vector<StrandGeometry> geo(1);
    for (int st = 0; st < 2; ++st) {
      const auto& S = r.stages[st];
      geo[0].vertices = S.strands[0].vertices;
      geo[0].directors = S.strands[0].directors;
      geo[0].rest_edge_length = S.strands[0].rest_edge_length;
      geo[0].stiffness = S.strands[0].stiffness;
      const auto q = dofs_from_geometry(sc, geo);
      std::vector<std::vector<double>> fixed = q;
      if (st == 1) {
        std::vector<StrandGeometry> g1(1);
        g1[0] = geo[0];
        g1[0].vertices = r.stages[0].strands[0].vertices;
        g1[0].directors = r.stages[0].strands[0].directors;
        fixed = dofs_from_geometry(sc, g1);
      }
      StageProblem bp = make_stage(st == 0 ? StageKind::Elastica : StageKind::Twisted, sc, {0}, fixed, q);
      EdgeStageProblem ep(bp);
      std::vector<double> x(ep.num_variables());
      ep.start_point(x);
      const auto s = newton_stationarity(ep, x);
      std::printf("n %6d stage %d status %-10s E %.12f measure %.3e floor %.3e min %d\n", edges, st + 1,
                  S.status.c_str(), S.energy.total(), s.measure, s.floor, s.minimum);
      for (bool smooth : {true, false})
        for (double rise : {1e-9, 1e-6}) {
          const auto v = tangent_direction(ep, x, trial_direction(ep.num_variables(), 3, smooth));
          const auto xo = offset_by_energy(ep, x, v, rise);
          const auto so = newton_stationarity(ep, xo);
          std::printf("    %s rise %.0e: actual %.3e measure %.3e floor %.3e\n", smooth ? "smooth" : "white ", rise,
                      (ep.energy(xo) - ep.energy(x)) / ep.energy(x), so.measure, so.floor);
        }
    }
  }
}
