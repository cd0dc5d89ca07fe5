#include "iss/stability.hpp"

#include <Eigen/Dense>
#include <numeric>

#include "iss/reference_stage_problem.hpp"

namespace iss {

ReducedCurvature reduced_curvature(Problem& p, std::span<const double> x) {
  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> g(n);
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
  const Eigen::VectorXd lam = m > 0 ? Eigen::VectorXd(qr.solve(-gv)) : Eigen::VectorXd();
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  {
    const auto& hs = p.hessian_structure();
    std::vector<double> v(hs.size());
    p.hessian_values(x, 1.0, std::span<const double>(lam.data(), static_cast<size_t>(m)), v);
    for (size_t e = 0; e < hs.size(); ++e) {
      H(hs[e].row, hs[e].col) += v[e];
      if (hs[e].row != hs[e].col) H(hs[e].col, hs[e].row) += v[e];
    }
  }
  const int rank = m > 0 ? static_cast<int>(qr.rank()) : 0;
  ReducedCurvature c;
  c.dimension = n - rank;
  if (c.dimension == 0) return c;
  const Eigen::MatrixXd Z = m > 0 ? Eigen::MatrixXd(Eigen::MatrixXd(qr.householderQ()).rightCols(n - rank))
                                  : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd R = Z.transpose() * H * Z;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (R + R.transpose()), Eigen::EigenvaluesOnly);
  c.eigenvalues.assign(eig.eigenvalues().data(), eig.eigenvalues().data() + eig.eigenvalues().size());
  c.smallest = eig.eigenvalues().minCoeff();
  c.largest = eig.eigenvalues().maxCoeff();
  return c;
}

ReducedCurvature stage_reduced_curvature(StageKind kind, const Scene& scene,
                                         const std::vector<std::vector<double>>& fixed_source,
                                         const std::vector<StrandGeometry>& geometry,
                                         const std::vector<SceneOverlap>& overlaps, OverlapForm form) {
  std::vector<int> all(scene.strands.size());
  std::iota(all.begin(), all.end(), 0);
  const auto q = dofs_from_geometry(scene, geometry);
  const StageProblem bishop = make_stage(kind, scene, all, fixed_source, q, overlaps, form);
  ReferenceStageProblem ref(bishop);
  const auto scaled = ScaledProblem::from_suggestion(ref);
  Problem& p = scaled ? static_cast<Problem&>(*scaled) : static_cast<Problem&>(ref);
  std::vector<double> x(p.num_variables());
  p.start_point(x);  // the reference stage starts at the geometry it was built from
  return reduced_curvature(p, x);
}

std::vector<ReducedCurvature> result_curvatures(const Scene& scene, const LoadedResult& r) {
  // Clamps from the scene for stage I, from stage I's shape after it; overlaps from the previous shape.
  std::vector<std::vector<double>> fixed_source, previous;
  for (const auto& spec : scene.strands) fixed_source.push_back(elastica_start(spec, make_rod(spec)));
  previous = fixed_source;
  std::vector<ReducedCurvature> out;
  for (const auto& st : r.stages) {
    const auto overlaps = st.kind == StageKind::Interlaced ? select_overlaps(scene, previous) : std::vector<SceneOverlap>{};
    out.push_back(stage_reduced_curvature(st.kind, scene, fixed_source, st.geometry, overlaps, r.overlap));
    previous = dofs_from_geometry(scene, st.geometry);
    if (st.kind == StageKind::Elastica) fixed_source = previous;
  }
  return out;
}

}  // namespace iss
