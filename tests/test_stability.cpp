// Second-order look at the stage III equilibria of the case study: the verdict certifies first-order
// points (feasible, KKT residual small), which may be minima or saddles of the energy on the
// constraints. Here the Hessian of the Lagrangian (reference frames, least-squares multipliers) is
// reduced to the null space of the constraint Jacobian, in the problem's unit-free numbers: all its
// eigenvalues positive means a strict local minimum, a shape a real woven structure can hold.
#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>
#include <numeric>
#include <string>
#include <vector>

#include "backends.hpp"
#include "case_study.hpp"
#include "cli.hpp"
#include "iss/check.hpp"
#include "iss/pipeline.hpp"
#include "iss/result_io.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stability.hpp"
#include "iss/stages.hpp"
#include "source_tree.hpp"

using namespace iss;
using iss::test::scene_path;
using iss::test::source_path;

namespace {

std::vector<StrandGeometry> geometry_of(const StageResult& st) {
  std::vector<StrandGeometry> g;
  for (const auto& s : st.strands) g.push_back({s.vertices, s.directors, s.rest_edge_length, s.stiffness});
  return g;
}

// The stage III point of a pipeline result, rebuilt from stages I and II as the pipeline built it.
ReducedCurvature stage_iii_reduced_curvature(const Scene& sc, const PipelineResult& r) {
  REQUIRE(r.stages.size() == 3);
  const auto q_fixed = dofs_from_geometry(sc, geometry_of(r.stages[0]));
  const auto overlaps = select_overlaps(sc, dofs_from_geometry(sc, geometry_of(r.stages[1])));
  return stage_reduced_curvature(StageKind::Interlaced, sc, q_fixed, geometry_of(r.stages[2]), overlaps,
                                 OverlapForm::Vector);
}

}  // namespace

// Newton only accepts steps of a KKT matrix with the right inertia and stops with no Hessian shift, so
// the point it returns must be a strict local minimum. ipopt-exact's could be a saddle in general; on
// these scenes it is a strict minimum too, including variant 2, where the two back-ends stop at
// different equilibria (README, "Stage III has several equilibria", rests on this).
TEST_CASE("the stage III equilibria of newton and ipopt-exact on the case study are strict local minima",
          "[stability][newton]") {
  for (const char* name : {"case-study-v1", "case-study-v2", "case-study-order-1-3-2"}) {
    const Scene sc = read_scene_file(scene_path(name));
    for (const std::string& solver : iss::test::built({"newton", "ipopt-exact"})) {
      PipelineOptions po;
      po.frame = Frame::Reference;
      const auto r = run_pipeline(sc, solver, find_solver(solver)->solve, po);
      REQUIRE(r.stages.size() == 3);
      REQUIRE(r.stages[2].status == StageStatus::Converged);
      const auto c = stage_iii_reduced_curvature(sc, r);
      INFO(name << ", " << solver << ": stage III energy " << r.stages[2].energy.total() << " J, reduced Hessian ("
                << c.dimension << " directions) eigenvalues " << c.smallest << " .. " << c.largest);
      CHECK(c.dimension > 0);
      CHECK(c.smallest > 1e-8 * c.largest);
    }
  }
}

TEST_CASE("iss check --curvature prints each stage's second-order class", "[stability][cli]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("iss-curvature-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string scene = scene_path("case-study-v1");
  const std::string result = (dir / "r.json").string(), out = (dir / "out.txt").string();
  using iss::test::quoted;
  const std::string iss = quoted(iss::test::iss_binary());
  REQUIRE(std::system((iss + " solve " + quoted(scene) + " --solver newton --out " + quoted(result) + " >/dev/null").c_str()) == 0);
  REQUIRE(std::system((iss + " check --curvature " + quoted(scene) + " " + quoted(result) + " >" + quoted(out)).c_str()) == 0);
  const std::string text = iss::test::slurp(out);
  INFO(text);
  // The case study's three stages: strict local minima (stage III: the test above, 156 directions).
  for (const char* stage : {"elastica", "twisted", "interlaced"})
    CHECK(text.find(std::string("  ") + stage) != std::string::npos);
  size_t count = 0;
  for (size_t at = text.find("strict local minimum"); at != std::string::npos; at = text.find("strict local minimum", at + 1))
    ++count;
  CHECK(count == 3);
  CHECK(text.find("reduced Hessian (156 directions)") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("the verdict refuses a saddle: a stage II point ipopt-exact called converged", "[stability][verdict]") {
  // tests/data/saddle: a scene of the metamorphic suite (b0031-reverse, scripts/make-metamorphic-scenes.py)
  // and ipopt-exact's result on it, written when the verdict was first order only: its stage II is
  // feasible and stationary (measure 6e-13) but a saddle, 37 J above the minimum newton finds. The
  // verdict must not call it converged; stages I and III are strict minima and stay converged.
  const std::string dir = source_path("tests/data/saddle/");
  const Scene sc = read_scene_file(dir + "scene.json");
  const LoadedResult r = read_result_file(dir + "ipopt-exact-result.json");
  REQUIRE(r.stages.size() == 3);
  REQUIRE(r.stages[1].status == StageStatus::Converged);  // as it was written
  const CheckReport rep = check_result(sc, r, VerdictTolerances{});
  REQUIRE(rep.stages.size() == 3);
  const auto& v = rep.stages[1].verdict;
  CHECK(v.feasible);
  CHECK(v.stationary);
  CHECK(v.second_order == Verdict::SecondOrder::NotMinimum);
  CHECK_FALSE(v.converged());
  for (int k : {0, 2}) {
    INFO("stage " << k + 1);
    CHECK(rep.stages[k].verdict.converged());
  }
  REQUIRE(rep.mismatches.size() == 1);
  CHECK(rep.mismatches[0].find("stages[1] (twisted): status 'converged' but the recomputed verdict is not converged") !=
        std::string::npos);
  const auto rc = result_curvatures(sc, r);
  CHECK(rc[1].saddle());
  CHECK(rc[0].strict_minimum());
}
