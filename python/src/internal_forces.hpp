#pragma once
// Internal forces of a stage's shape (docs/python.md, "Internal forces"): bending and twisting
// moments from the section's stiffnesses and the discrete curvatures and twists (docs/model.md),
// axial forces from the multipliers of the edge-length constraints.
#include <string>
#include <vector>

#include "iss/result_io.hpp"

namespace iss::python {

struct StrandForces {
  std::string id;
  // At the interior vertices 1 ... n-1 (n-1 values): the curvature binormal's components on m1 and
  // m2 (the mean of the two edges' frames) over the Voronoi half-length e-bar, 1/m; the twist rate,
  // rad/m; the moments about m1 (B2 kappa_1), about m2 (B1 kappa_2) and about t (GJ twist rate), N m.
  std::vector<double> curvature_m1, curvature_m2, twist_rate;
  std::vector<double> moment_m1, moment_m2, twisting_moment;
  // Per edge 0 ... n-1: the axial force, N, positive in tension: the multiplier of the edge's length
  // constraint plus the bending energy's sensitivity to that length; NaN for an edge the stage
  // clamps instead (edges 0 and n-1 of stages II and III).
  std::vector<double> axial_force;
};

struct StageForces {
  std::vector<StrandForces> strands;
  // max |g + A^T lambda| / max(1, |g|) at the multipliers used: how well they balance the energy's
  // gradient (the verdict's KKT residual, up to its norm).
  double multiplier_residual = 0;
};

// The moments of one strand's shape (no multipliers: axial_force left empty).
StrandForces strand_moments(const std::string& id, const StrandGeometry& g);

// Stage `stage` (an index into result.stages) rebuilt as `iss check` rebuilds it, in the scene's
// units: moments per strand, and the least-squares multipliers at the point (those the verdict
// computes), dense (meant, as the stability check, for stages of up to a few thousand unknowns).
StageForces stage_forces(const Scene& scene, const LoadedResult& result, size_t stage);

}  // namespace iss::python
