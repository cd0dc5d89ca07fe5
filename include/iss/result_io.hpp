#pragma once
// iss-result/1 files (formats.md): written whole or not at all (iss/output_file.hpp), and read back
// for `iss check`.
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "iss/pipeline.hpp"

namespace iss {

nlohmann::json result_to_json(const PipelineResult& r);

// One stage as read from a result file.
struct LoadedStage {
  StageKind kind = StageKind::Elastica;
  StageStatus status = StageStatus::Failed;
  RodEnergy energy;
  double max_violation = 0, kkt_residual = 0, stationarity = 0;
  std::vector<std::string> ids;
  std::vector<StrandGeometry> geometry;
  std::vector<RodEnergy> strand_energy;  // when the file gives them per strand
  std::vector<OverlapResult> overlaps;
  // What the writer records besides the geometry and the verdict's numbers; a file without these
  // keys (they are not needed by `iss check`) leaves them at their defaults.
  int iterations = 0, subproblems = 0, largest_subproblem_iterations = 0;
  double edge_iterations = 0, wall_time_s = 0;
  double stationarity_floor = std::numeric_limits<double>::quiet_NaN();
  bool stable = false;
  EvaluationCounts evaluations;
  SolverExit solver_exit = SolverExit::Failure;
  std::string solver_message;
  std::vector<IterationRecord> history;
};
struct LoadedResult {
  std::string scene;
  std::string solver;
  OverlapForm overlap = OverlapForm::Vector;
  // Optional as the stage extras above: the back-end's options, the frame it was handed, stage I's form.
  SolverOptions options;
  Frame frame = Frame::Bishop;
  bool planar_elastica = false;
  double start_perturbation = 0.0;
  std::uint64_t perturbation_seed = 1;
  std::vector<LoadedStage> stages;
  // The finest level's edges over the scene's, for an `iss solve --accuracy` result (1 otherwise):
  // its shapes have the scene's edge counts times this.
  int refinement = 1;
};
// The result a loaded file describes (for warm starts and re-saving): every field the file records;
// per-strand energies and stiffnesses from the file.
PipelineResult to_pipeline_result(const LoadedResult& r);
// Throws std::runtime_error "FILE: PATH: reason" on malformed files.
LoadedResult read_result_file(const std::string& path);
// The same from the file's text; `file_name` is for messages.
LoadedResult parse_result(const std::string& text, const std::string& file_name);

}  // namespace iss
