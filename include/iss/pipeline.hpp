#pragma once
// The form-finding pipeline: stage I strand by strand, stage II strand by strand, stage III per
// connected component of the overlap graph (strands without overlaps carried from stage II).
// Any back-end plugs in as a SolveFunction; every stage's status is the workbench's verdict.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "iss/free_energy.hpp"
#include "iss/stages.hpp"
#include "iss/verdict.hpp"

namespace iss {

// The parametrisation a back-end is handed. The verdict is always computed in the Bishop one.
enum class Frame { Bishop, Reference };
const char* frame_name(Frame f);  // bishop, reference

struct PipelineOptions {
  StageKind last_stage = StageKind::Interlaced;
  Frame frame = Frame::Bishop;  // Reference: exact Hessians (reference_stage_problem.hpp)
  OverlapForm overlap = OverlapForm::Vector;
  VerdictTolerances verdict;
  SolverOptions solver;  // time_limit_s is the budget of one stage
  // Perturbed starting points (stress tests): every stage's start is moved by perturb_start
  // (stages.hpp) with this amplitude (x e-bar for vertices, radians for angles) and seed. 0: the
  // unperturbed starts, bit for bit.
  double start_perturbation = 0.0;
  std::uint64_t perturbation_seed = 1;
  // Stage I as the planar elastica (planar_elastica_problem.hpp: in-plane coordinates, no angles)
  // instead of the full 3D stage, for every back-end; the shape is mapped back to the 3D strand and
  // assessed as always. Frame then applies to stages II and III only. On by default: measured
  // (results/planar-elastica/), it cuts newton's stage I time 15-fold and lets more peers converge.
  bool planar_elastica = true;
  std::function<void(const std::string&)> log;  // progress lines, optional
};

struct StrandResult {
  std::string id;
  double rest_edge_length = 0;
  SectionStiffness stiffness;
  std::vector<Vec3> vertices, directors;
  RodEnergy energy;
};

struct OverlapResult {
  std::string top, bottom;
  int top_vertex = 0, bottom_vertex = 0;
  double offset = 0;
};

struct StageResult {
  StageKind kind = StageKind::Elastica;
  std::string status;          // the verdict (verdict.hpp)
  std::string solver_message;  // the back-end's own words
  std::string solver_exit;     // the back-end's own claim (success, max_iterations, ...)
  int iterations = 0;  // summed over the subproblems
  int subproblems = 0;
  int largest_subproblem_iterations = 0;  // the most any one subproblem (strand, component) took
  EvaluationCounts evaluations;
  double wall_time_s = 0;
  RodEnergy energy;
  double max_violation = 0, kkt_residual = 0;
  std::vector<StrandResult> strands;
  std::vector<OverlapResult> overlaps;
  std::vector<IterationRecord> history;
};

struct PipelineResult {
  std::string scene;
  std::string solver;
  SolverOptions options;
  OverlapForm overlap = OverlapForm::Vector;
  Frame frame = Frame::Bishop;
  double start_perturbation = 0.0;
  std::uint64_t perturbation_seed = 1;
  bool planar_elastica = false;
  std::vector<StageResult> stages;
  bool all_converged() const;
};

PipelineResult run_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                            const PipelineOptions& options);

// Overlaps of stage III, chosen on the stage II shapes (nearest vertices, ties to the lower index).
// Throws SceneError when a handle's nearest vertex is clamped (0, 1, n-1 or n).
std::vector<SceneOverlap> select_overlaps(const Scene& scene, const std::vector<std::vector<double>>& q_twisted);

// Re-evaluation of one stage from geometry alone (what `iss check` and the pipeline both use):
// the stage is rebuilt with its clamps from `fixed_source` (the previous stage's shape), the point is
// recovered from vertices and directors, and energies, violation and verdict computed.
struct StageAssessment {
  std::vector<RodEnergy> energies;  // per strand, parametrisation-free
  RodEnergy total;
  double max_violation = 0;
  Verdict verdict;
};
StageAssessment assess_stage(StageKind kind, const Scene& scene, const std::vector<std::vector<double>>& fixed_source,
                             const std::vector<StrandGeometry>& geometry, const std::vector<SceneOverlap>& overlaps,
                             OverlapForm form, const VerdictTolerances& tol);

// Bishop DOFs of every strand from a stage's geometry.
std::vector<std::vector<double>> dofs_from_geometry(const Scene& scene, const std::vector<StrandGeometry>& geometry);

}  // namespace iss
