#pragma once
// iss-result/1 files (formats.md): written whole or not at all, and read back for `iss check`.
#include <nlohmann/json.hpp>
#include <string>

#include "iss/pipeline.hpp"

namespace iss {

nlohmann::json result_to_json(const PipelineResult& r);

// Writes to a temporary file beside `path`, flushes, then renames over it: a failed or interrupted
// write never leaves a truncated file or clobbers an earlier result. Throws std::runtime_error.
void write_file_atomically(const std::string& path, const std::string& content);

// One stage as read from a result file.
struct LoadedStage {
  StageKind kind = StageKind::Elastica;
  std::string status;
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
};
// Throws std::runtime_error "FILE: PATH: reason" on malformed files.
LoadedResult read_result_file(const std::string& path);

}  // namespace iss
