#pragma once
// The form-finding pipeline: stage I strand by strand, stage II strand by strand, stage III per
// connected component of the overlap graph (strands without overlaps carried from stage II).
// Any back-end plugs in as a SolveFunction; every stage's status is the workbench's verdict.
#include <optional>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "iss/free_energy.hpp"
#include "iss/stage_status.hpp"
#include "iss/stages.hpp"
#include "iss/verdict.hpp"

namespace iss {

// The parametrisation a back-end is handed. The verdict is always computed from the geometry.
//   Bishop:    the paper's Bishop frames, vertex unknowns (stage_problem.hpp);
//   Reference: reference frames transported in time, vertex unknowns, exact Hessians
//              (reference_stage_problem.hpp);
//   Edges:     reference frames with edge-vector unknowns, exact Hessians, a KKT matrix whose
//              condition grows like n^2 instead of n^4 (edge_stage_problem.hpp).
enum class Frame { Bishop, Reference, Edges };
template <>
struct EnumWords<Frame> {
  static constexpr const char* what = "frame";
  static constexpr std::array<std::pair<Frame, const char*>, 3> words{
      {{Frame::Bishop, "bishop"}, {Frame::Reference, "reference"}, {Frame::Edges, "edges"}}};
};

// The parametrisation with exact Hessians for a scene: vertex unknowns (Reference) while every strand
// has at most kEdgeUnknownsAbove edges, edge-vector unknowns (Edges) beyond, where the vertex form's
// condition number (~ (B1/B2) n^4) leaves the soft modes to rounding (docs/verdict.md). Used by the
// automatic choice for back-ends that need Hessians and by the verdict's stationarity measure.
constexpr int kEdgeUnknownsAbove = 1000;
Frame hessian_frame(const Scene& scene);
// What `--frame auto` (and a study's default) hands a back-end: the Hessian frame of the scene when
// it needs exact Hessians, which only those provide; the paper's Bishop frames otherwise.
inline Frame auto_frame(bool needs_hessian, const Scene& scene) {
  return needs_hessian ? hessian_frame(scene) : Frame::Bishop;
}

struct PipelineResult;
class StageCache;  // stage_cache.hpp

struct PipelineOptions {
  StageKind last_stage = StageKind::Interlaced;
  Frame frame = Frame::Bishop;
  // Set by set_auto_frame for a Hessian frame: with `frame` Reference, a solved scene with a strand
  // above kEdgeUnknownsAbove edges gets edge-vector unknowns instead, so the finer levels of
  // --accuracy pass to them as a single solve of that level would; coarser levels keep `frame`
  // (--nested from a long scene stays in edge vectors throughout, which takes fewer iterations
  // there, docs/accuracy.md).
  bool edge_unknowns_for_long_strands = false;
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
  // assessed as always. Frame then applies to stages II and III only, except that Frame::Edges
  // (edge-vector unknowns, for strands too long for a vertex form) keeps the full stage I in them. On
  // by default: measured (results/planar-elastica/), it cuts newton's stage I time 15-fold and lets
  // more peers converge.
  bool planar_elastica = true;
  // Threads for the independent subproblems of a stage (stage I and II strands, stage III's connected
  // groups); 0: the machine's cores. With more than one and no stage cache, each stage's verdict also
  // runs on a thread of its own, beyond this count, beside the later stages' solves (the next stage
  // needs only the stage's geometry). The result is the same bit for bit whatever the count (times
  // aside: a stage's wall time then shares the cores with earlier stages' verdicts; histories record
  // the subproblems as if run one after another). Only for a reentrant
  // back-end: newton is; the library back-ends are not promised to be (MUMPS, for one), so studies
  // and comparisons run with 1.
  int threads = 1;
  std::function<void(const std::string&)> log;  // progress lines, optional
  // Warm start (docs/accuracy.md): every stage that `start` has starts from its shape, resampled to
  // the scene's edge counts (resample_strand), instead of the usual start; the clamps and overlaps
  // are this run's own. Its strands must be the scene's, in order. Perturbations apply on top.
  const PipelineResult* start = nullptr;
  // Reuse of what was solved before (stage_cache.hpp, docs/model.md "The stage cache"): a stage whose
  // inputs all equal those of a stage in the cache, solved there from its usual start, is taken from it
  // bit for bit (StageResult::reused_from names run_label of the run that solved it); otherwise, with
  // reuse_subproblems, each strand (stages I, II) or overlap component (stage III) whose inputs are
  // unchanged is taken from the cache, and only the others are solved, from the warm start when there is
  // one. What this run solves is stored. Null: no cache, every stage solved.
  StageCache* cache = nullptr;
  std::string run_label;
  // Off in studies, so that a stage's iterations and times are always those of the whole stage.
  bool reuse_subproblems = true;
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
  int top_vertex = 0, bottom_vertex = 0;  // interpolated: the first vertex of each point's edge
  double offset = 0;
  CrossingPoint point = CrossingPoint::NearestVertex;
  double top_arc_length = 0, bottom_arc_length = 0;  // interpolated: the material points' arc lengths (m)
};

struct StageResult {
  StageKind kind = StageKind::Elastica;
  StageStatus status = StageStatus::Failed;      // the verdict (verdict.hpp)
  std::string solver_message;                    // the back-end's own words
  SolverExit solver_exit = SolverExit::Failure;  // the back-end's own claim: the first subproblem's other than Success
  int iterations = 0;  // summed over the subproblems
  int subproblems = 0;
  int largest_subproblem_iterations = 0;  // the most any one subproblem (strand, component) took
  // Iterations times the edges they were taken on, summed over subproblems (and over the levels of a
  // nested run): the work that a cost linear in the size is proportional to.
  double edge_iterations = 0;
  EvaluationCounts evaluations;
  double wall_time_s = 0;
  RodEnergy energy;
  double max_violation = 0, kkt_residual = 0;
  // The verdict's stationarity measure, its rounding floor (NaN: not estimated) and whether the
  // reduced Hessian is known to be positive definite there (verdict.hpp, Verdict::second_order).
  double stationarity = 0, stationarity_floor = 0;
  bool stable = false;
  std::vector<StrandResult> strands;
  std::vector<OverlapResult> overlaps;
  std::vector<IterationRecord> history;
  // Empty when this run solved the stage; else the run_label of the run it was taken from, whole
  // (iterations, evaluations, times and history are that run's).
  std::string reused_from;
  // Subproblems taken from the cache rather than solved (their cost is not in this stage's counts).
  int reused_subproblems = 0;
};

// What `iss solve --accuracy` found (accuracy.hpp, docs/accuracy.md): the levels solved, and per
// stage the Richardson estimate of the continuum energy from the finest levels.
struct AccuracyLevel {
  int edges = 0;                        // the scene's first strand's edges at this level
  std::vector<double> energies;         // per stage, in stage order
  std::vector<double> stationarity;     // per stage: the verdict's measure (the solver's relative error)
  double wall_time_s = 0;               // the stages' solves (StageResult::wall_time_s), as a study counts
  double elapsed_s = 0;                 // the whole level: set-up, solves and verdicts, what a user waits
};
struct AccuracyEstimate {
  StageKind kind = StageKind::Elastica;
  bool asymptotic = false;  // the last two observed orders agree (accuracy.hpp)
  double energy = 0;        // the extrapolated continuum energy E_inf
  double order = 0;         // the observed order p of the finest three levels
  double uncertainty = 0;   // |E_inf - the extrapolation one level coarser|
  // The finest level's estimated total relative error: |E - E_inf| / |E_inf| + uncertainty / |E_inf|
  // + the solver's (the verdict's stationarity measure).
  double relative_error = 0;
};
struct AccuracyReport {
  double target = 0;
  int refinement = 1;  // the finest level's edges over the scene's (a power of two)
  std::vector<AccuracyLevel> levels;
  std::vector<AccuracyEstimate> estimate;
};

// What `--frame auto` (and a study's default) sets: auto_frame for the scene and, for a Hessian
// frame, edge-vector unknowns at any solved level that needs them
// (PipelineOptions::edge_unknowns_for_long_strands).
inline void set_auto_frame(PipelineOptions& options, bool needs_hessian, const Scene& scene) {
  options.frame = auto_frame(needs_hessian, scene);
  options.edge_unknowns_for_long_strands = needs_hessian;
}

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
  std::optional<AccuracyReport> accuracy;  // set by run_accuracy_pipeline only
  bool all_converged() const;
};

PipelineResult run_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                            const PipelineOptions& options);

// Nested iteration (docs/accuracy.md): the pipeline at every level of nested_levels(edges, coarsest)
// (each strand's edge count halved alike), each level warm-started from the one before; returns the
// finest level's result, whose iterations, evaluations and times are summed over the levels (the
// cost of getting there). A scene whose strands are all below 2 coarsest edges runs once.
PipelineResult run_nested_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                                   const PipelineOptions& options, int coarsest_edges = 64);

// Overlaps of stage III, chosen on the stage II shapes (nearest vertices, ties to the lower index).
// Throws SceneError when a handle's nearest vertex is clamped (0, 1, n-1 or n).
// `models` are the scene's (StrandModels(scene)); each overload without them builds them.
std::vector<SceneOverlap> select_overlaps(const Scene& scene, const StrandModels& models,
                                          const std::vector<std::vector<double>>& q_twisted);
std::vector<SceneOverlap> select_overlaps(const Scene& scene, const std::vector<std::vector<double>>& q_twisted);

// Re-evaluation of one stage from geometry alone (what `iss check` and the pipeline both use):
// the stage is rebuilt with its clamps from `fixed_source` (the scene's for stage I, the stage I shape
// after it), the point is recovered from vertices and directors, and energies, violation and verdict
// computed, second order included (Verdict::second_order, kDenseSecondOrderLimit).
struct StageAssessment {
  std::vector<RodEnergy> energies;  // per strand, parametrisation-free
  RodEnergy total;
  double max_violation = 0;
  Verdict verdict;
};
// Up to this many unknowns assess_stage checks second order with the dense reduced Hessian where the
// KKT inertia does not certify a minimum (verdict.hpp, Verdict::second_order): a few seconds at most.
constexpr int kDenseSecondOrderLimit = 1500;

StageAssessment assess_stage(StageKind kind, const Scene& scene, const StrandModels& models,
                             const std::vector<std::vector<double>>& fixed_source,
                             const std::vector<StrandGeometry>& geometry, const std::vector<SceneOverlap>& overlaps,
                             OverlapForm form, const VerdictTolerances& tol);
StageAssessment assess_stage(StageKind kind, const Scene& scene, const std::vector<std::vector<double>>& fixed_source,
                             const std::vector<StrandGeometry>& geometry, const std::vector<SceneOverlap>& overlaps,
                             OverlapForm form, const VerdictTolerances& tol);

// The verdict at a Bishop stage's start point: feasibility and the KKT residual from the stage, the
// stationarity measure in the parametrisation with Hessians that hessian_frame picks for strands
// of `edges` edges (or more), its frames taken at that point. What assess_stage uses.
Verdict assess_start(StageProblem& stage, int edges, const VerdictTolerances& tol = {});

// Bishop DOFs of every strand from a stage's geometry.
std::vector<std::vector<double>> dofs_from_geometry(const StrandModels& models,
                                                    const std::vector<StrandGeometry>& geometry);
std::vector<std::vector<double>> dofs_from_geometry(const Scene& scene, const std::vector<StrandGeometry>& geometry);

}  // namespace iss
