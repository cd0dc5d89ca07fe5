// Second-order look at the stage III equilibria of the case study: the verdict certifies first-order
// points (feasible, KKT residual small), which may be minima or saddles of the energy on the
// constraints. Here the Hessian of the Lagrangian (reference frames, least-squares multipliers) is
// reduced to the null space of the constraint Jacobian, in the problem's unit-free numbers: all its
// eigenvalues positive means a strict local minimum, a shape a real woven structure can hold.
#include <catch2/catch.hpp>

#include <Eigen/Dense>

#include <numeric>
#include <string>
#include <vector>

#include "backends.hpp"
#include "case_study.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stages.hpp"

using namespace iss;

namespace {

std::vector<StrandGeometry> geometry_of(const StageResult& st) {
  std::vector<StrandGeometry> g;
  for (const auto& s : st.strands) g.push_back({s.vertices, s.directors, s.rest_edge_length, s.stiffness});
  return g;
}

struct ReducedCurvature {
  double smallest = 0, largest = 0;
  int dimension = 0;
};

// Eigenvalues of Z^T H Z at the stage III point of a pipeline result, Z an orthonormal basis of the
// null space of the Jacobian (from a column-pivoted QR of A^T), H the Hessian of the Lagrangian at the
// least-squares multipliers, in the scaled problem of Problem::scaling.
ReducedCurvature stage_iii_reduced_curvature(const Scene& sc, const PipelineResult& r) {
  REQUIRE(r.stages.size() == 3);
  const auto q_fixed = dofs_from_geometry(sc, geometry_of(r.stages[0]));
  const auto overlaps = select_overlaps(sc, dofs_from_geometry(sc, geometry_of(r.stages[1])));
  const auto q3 = dofs_from_geometry(sc, geometry_of(r.stages[2]));
  std::vector<int> all(sc.strands.size());
  std::iota(all.begin(), all.end(), 0);
  const StageProblem bishop = make_stage(StageKind::Interlaced, sc, all, q_fixed, q3, overlaps, OverlapForm::Vector);
  ReferenceStageProblem ref(bishop);
  const auto scaled = ScaledProblem::from_suggestion(ref);
  REQUIRE(scaled);
  ScaledProblem& p = *scaled;

  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> x(n), g(n);
  p.start_point(x);
  p.gradient(x, g);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, n);
  {
    const auto& js = p.jacobian_structure();
    std::vector<double> v(js.size());
    p.jacobian_values(x, v);
    for (size_t e = 0; e < js.size(); ++e) A(js[e].row, js[e].col) += v[e];
  }
  const Eigen::Map<const Eigen::VectorXd> gv(g.data(), n);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A.transpose());
  const Eigen::VectorXd lam = qr.solve(-gv);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  {
    const auto& hs = p.hessian_structure();
    std::vector<double> v(hs.size());
    p.hessian_values(x, 1.0, std::span<const double>(lam.data(), m), v);
    for (size_t e = 0; e < hs.size(); ++e) {
      H(hs[e].row, hs[e].col) += v[e];
      if (hs[e].row != hs[e].col) H(hs[e].col, hs[e].row) += v[e];
    }
  }
  const int rank = static_cast<int>(qr.rank());
  const Eigen::MatrixXd Q = qr.householderQ();
  const Eigen::MatrixXd Z = Q.rightCols(n - rank);
  const Eigen::MatrixXd R = Z.transpose() * H * Z;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (R + R.transpose()));
  return {eig.eigenvalues().minCoeff(), eig.eigenvalues().maxCoeff(), n - rank};
}

}  // namespace

// Newton only accepts steps of a KKT matrix with the right inertia and stops with no Hessian shift, so
// the point it returns must be a strict local minimum. ipopt-exact's could be a saddle in general; on
// these scenes it is a strict minimum too, including variant 2, where the two back-ends stop at
// different equilibria (README, "Stage III has several equilibria", rests on this).
TEST_CASE("the stage III equilibria of newton and ipopt-exact on the case study are strict local minima",
          "[stability][newton]") {
  for (const char* name : {"case-study-v1", "case-study-v2", "case-study-order-1-3-2"}) {
    const Scene sc = read_scene_file(std::string(ISS_SOURCE_DIR) + "/studies/scenes/" + name + ".json");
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
