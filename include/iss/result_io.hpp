#pragma once
// iss-result/1 files (formats.md): written whole or not at all (iss/output_file.hpp), and read back
// for `iss check`.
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
};
struct LoadedResult {
  std::string scene;
  std::string solver;
  OverlapForm overlap = OverlapForm::Vector;
  std::vector<LoadedStage> stages;
  // The finest level's edges over the scene's, for an `iss solve --accuracy` result (1 otherwise):
  // its shapes have the scene's edge counts times this.
  int refinement = 1;
};
// Throws std::runtime_error "FILE: PATH: reason" on malformed files.
LoadedResult read_result_file(const std::string& path);
// The same from the file's text; `file_name` is for messages.
LoadedResult parse_result(const std::string& text, const std::string& file_name);

}  // namespace iss
