// Every back-end on the case study: stage I against the exact discrete elastica, and on stages II and
// III of variant 1 the verdicts, with agreement (or distinct equilibria) between converged back-ends.
#include <catch2/catch.hpp>

#include <map>

#include "backends.hpp"
#include "case_study.hpp"
#include "iss/pipeline.hpp"
#include "iss/solvers/registry.hpp"

using namespace iss;
using namespace iss::test;

namespace {

// Budgets as in studies/case-study.json, so the tests see what the study reports.
SolverOptions budget(const std::string& name) {
  SolverOptions o;
  o.time_limit_s = 20;
  if (name == "ipopt-lbfgs") o.max_iterations = 1000;
  if (name == "nlopt-slsqp" || name == "nlopt-auglag") o.max_iterations = 2000;
  if (name == "ceres-al" || name == "ceres-penalty" || name == "gsl-al") o.max_iterations = 50;
  return o;
}

PipelineResult solve(const Scene& sc, const std::string& name, StageKind last) {
  const auto* s = find_solver(name);
  REQUIRE(s != nullptr);
  PipelineOptions po;
  po.solver = budget(name);
  po.last_stage = last;
  set_auto_frame(po, s->needs_hessian, sc);
  return run_pipeline(sc, name, s->solve, po);
}

double exact_stage_one_energy(const Scene& sc) {
  double E = 0;
  for (const auto& s : sc.strands)
    E += planar_elastica(s.edges, rectangular_section(s.material).B2, s.length, s.span()).energy;
  return E;
}

double max_vertex_distance(const StageResult& a, const StageResult& b) {
  double d = 0;
  for (size_t s = 0; s < a.strands.size(); ++s)
    for (size_t i = 0; i < a.strands[s].vertices.size(); ++i)
      d = std::max(d, (a.strands[s].vertices[i] - b.strands[s].vertices[i]).norm());
  return d;
}

}  // namespace

TEST_CASE("stage I: the back-ends that reach the exact elastica do so to 1e-7 at 1e-9 m; the others say they did not",
          "[backends]") {
  const Scene sc = case_study_scene();
  const double exact = exact_stage_one_energy(sc);
  // Measured findings (closing note of the back-ends issue): within their study budgets these five
  // reach the exact energy; ipopt-lbfgs (quasi-Newton on a 625:1 stiffness ratio), nlopt-auglag
  // (its inner L-BFGS fails from the feasible start) and gsl-al do not, and the verdict says so.
  for (const std::string& name : built({"newton", "ipopt-exact", "nlopt-slsqp", "ceres-al", "ceres-penalty"})) {
    const auto r = solve(sc, name, StageKind::Elastica);
    const auto& st = r.stages[0];
    INFO(name << ": " << to_string(st.status) << ", E " << st.energy.total() << ", " << st.solver_message);
    CHECK(std::abs(st.energy.total() - exact) <= 1e-7 * exact);
    CHECK(st.max_violation <= 1e-9);
  }
  for (const std::string& name : built({"ipopt-lbfgs", "nlopt-auglag", "gsl-al"})) {
    const auto r = solve(sc, name, StageKind::Elastica);
    const auto& st = r.stages[0];
    INFO(name << ": " << to_string(st.status) << ", E " << st.energy.total() << ", " << st.solver_message);
    CHECK(st.status != StageStatus::Converged);
    CHECK(std::abs(st.energy.total() - exact) > 1e-7 * exact);
  }
}

TEST_CASE("stages II and III of variant 1: converged back-ends agree to 1e-6 or found distinct equilibria",
          "[backends]") {
  const Scene sc = case_study_scene();
  std::map<std::string, PipelineResult> runs;
  for (const auto& s : all_solvers()) runs[s.name] = solve(sc, s.name, StageKind::Interlaced);
  // The accurate pair must converge everywhere.
  for (const std::string& name : built({"newton", "ipopt-exact"}))
    for (const auto& st : runs[name].stages) {
      INFO(name << " " << to_string(st.kind));
      CHECK(st.status == StageStatus::Converged);
    }
  for (int k : {1, 2}) {
    for (const auto& [a, ra] : runs)
      for (const auto& [b, rb] : runs) {
        if (a >= b) continue;
        const auto& sa = ra.stages[k];
        const auto& sb = rb.stages[k];
        if (sa.status != StageStatus::Converged || sb.status != StageStatus::Converged) continue;
        const double dE = std::abs(sa.energy.total() - sb.energy.total()) / std::abs(sb.energy.total());
        const double dx = max_vertex_distance(sa, sb);
        INFO(to_string(sa.kind) << ": " << a << " " << sa.energy.total() << " J, " << b << " " << sb.energy.total()
                                 << " J, largest vertex distance " << dx << " m");
        // Either the same equilibrium (energies to 1e-6) or visibly different shapes.
        CHECK((dE <= 1e-6 || dx > 1e-3));
        if (dE <= 1e-6) CHECK(dx < 1e-3);
        WARN(to_string(sa.kind) << ": " << a << " vs " << b << ": relative energy difference " << dE
                                 << ", largest vertex distance " << dx << " m");
      }
  }
}
