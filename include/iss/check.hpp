#pragma once
// Re-checks a result file against its scene from vertices and directors alone (`iss check`).
#include <string>
#include <vector>

#include "iss/result_io.hpp"

namespace iss {

struct CheckReport {
  std::vector<std::string> mismatches;  // empty: the file is consistent
  std::vector<std::string> lines;       // one summary line per stage
  std::vector<StageAssessment> stages;  // the recomputed numbers and verdict of each stage checked
  bool ok() const { return mismatches.empty(); }
};

// Tolerances of the comparison: energies relative 1e-9; violation and KKT residual within
// 1e-12 + 1e-6 of their value (both are recomputed in the same way the pipeline computed them, so
// a clean file agrees to the last bits; the slack only absorbs printing).
CheckReport check_result(const Scene& scene, const LoadedResult& result, const VerdictTolerances& tol = {});

}  // namespace iss
