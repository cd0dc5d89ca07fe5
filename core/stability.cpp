#include "iss/stability.hpp"

#include <Eigen/Dense>
#include <numeric>

#include "iss/dense_multipliers.hpp"
#include "iss/reference_stage_problem.hpp"

namespace iss {

ReducedCurvature reduced_curvature(Problem& p, std::span<const double> x) {
  const int n = p.num_variables(), m = p.num_constraints();
  const DenseMultipliers d = dense_multipliers(p, x);
  const Eigen::VectorXd& lam = d.lambda;
  const auto& qr = d.jacobian_transpose_qr;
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

ReducedCurvature stage_reduced_curvature(StageKind kind, const Scene& scene, const StrandModels& models,
                                         const std::vector<std::vector<double>>& fixed_source,
                                         const std::vector<StrandGeometry>& geometry,
                                         const std::vector<SceneOverlap>& overlaps, OverlapForm form) {
  std::vector<int> all(scene.strands.size());
  std::iota(all.begin(), all.end(), 0);
  const auto q = dofs_from_geometry(models, geometry);
  const StageProblem bishop = make_stage(kind, scene, models, all, fixed_source, q, overlaps, form);
  ReferenceStageProblem ref(bishop);
  const auto scaled = ScaledProblem::from_suggestion(ref);
  Problem& p = scaled ? static_cast<Problem&>(*scaled) : static_cast<Problem&>(ref);
  std::vector<double> x(p.num_variables());
  p.start_point(x);  // the reference stage starts at the geometry it was built from
  return reduced_curvature(p, x);
}

ReducedCurvature stage_reduced_curvature(StageKind kind, const Scene& scene,
                                         const std::vector<std::vector<double>>& fixed_source,
                                         const std::vector<StrandGeometry>& geometry,
                                         const std::vector<SceneOverlap>& overlaps, OverlapForm form) {
  return stage_reduced_curvature(kind, scene, StrandModels(scene), fixed_source, geometry, overlaps, form);
}

std::vector<ReducedCurvature> result_curvatures(const Scene& scene, const LoadedResult& r) {
  // Clamps from the scene for stage I, from stage I's shape after it; overlaps from the previous shape.
  std::vector<std::vector<double>> fixed_source, previous;
  const StrandModels models(scene);
  for (size_t s = 0; s < scene.strands.size(); ++s) fixed_source.push_back(elastica_start(scene.strands[s], models.rods[s]));
  previous = fixed_source;
  std::vector<ReducedCurvature> out;
  for (const auto& st : r.stages) {
    const auto overlaps = st.kind == StageKind::Interlaced ? select_overlaps(scene, models, previous) : std::vector<SceneOverlap>{};
    out.push_back(stage_reduced_curvature(st.kind, scene, models, fixed_source, st.geometry, overlaps, r.overlap));
    previous = dofs_from_geometry(models, st.geometry);
    if (st.kind == StageKind::Elastica) fixed_source = previous;
  }
  return out;
}

}  // namespace iss
