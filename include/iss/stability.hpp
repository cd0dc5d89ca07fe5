#pragma once
// Second-order look at a stage's returned point. The verdict (verdict.hpp) certifies first-order
// points only: feasible, with a small KKT residual, which may be minima or saddles of the energy on
// the constraints. Here the Hessian of the Lagrangian at the least-squares multipliers is reduced to
// the null space of the constraint Jacobian, in the problem's unit-free numbers (Problem::scaling)
// and the reference frames (exact Hessians): all its eigenvalues positive means a strict local
// minimum, a shape a real structure can hold; a negative one, a saddle.
#include <vector>

#include "iss/pipeline.hpp"
#include "iss/result_io.hpp"

namespace iss {

struct ReducedCurvature {
  double smallest = 0, largest = 0;  // eigenvalues of Z^T H Z
  int dimension = 0;                 // of the null space
  std::vector<double> eigenvalues;   // all of them, ascending
  // The eigenvalues carry rounding errors of about 1e-16 of the largest; 1e-12 of it is well above.
  bool strict_minimum() const { return dimension == 0 || smallest > 1e-12 * largest; }
  bool saddle() const { return dimension > 0 && smallest < -1e-12 * largest; }
  const char* what() const { return strict_minimum() ? "strict local minimum" : saddle() ? "SADDLE" : "degenerate"; }
};

// At the point x of `problem` (dense: meant for stages of up to a few thousand unknowns).
ReducedCurvature reduced_curvature(Problem& problem, std::span<const double> x);

// At a stage's geometry, the stage rebuilt as assess_stage (pipeline.hpp) rebuilds it. `models` are
// the scene's (StrandModels(scene)); the overload without them builds them.
ReducedCurvature stage_reduced_curvature(StageKind kind, const Scene& scene, const StrandModels& models,
                                         const std::vector<std::vector<double>>& fixed_source,
                                         const std::vector<StrandGeometry>& geometry,
                                         const std::vector<SceneOverlap>& overlaps, OverlapForm form);
ReducedCurvature stage_reduced_curvature(StageKind kind, const Scene& scene,
                                         const std::vector<std::vector<double>>& fixed_source,
                                         const std::vector<StrandGeometry>& geometry,
                                         const std::vector<SceneOverlap>& overlaps, OverlapForm form);

// Every stage of a result file, each rebuilt from the stage before it as `iss check` rebuilds it
// (`iss check --curvature`). Throws SceneError when stage III's overlaps cannot be chosen.
std::vector<ReducedCurvature> result_curvatures(const Scene& scene, const LoadedResult& result);

}  // namespace iss
