#pragma once
// How a stage ended, by the workbench's verdict (verdict.hpp): the `status` of result files,
// runs.csv and the CLI's lines.
#include "iss/enum_words.hpp"

namespace iss {

enum class StageStatus {
  Converged,      // the verdict holds at the returned point
  MaxIterations,  // not converged, and the back-end stopped on its iteration limit
  TimeLimit,      // ... on its wall-time limit
  Infeasible,     // ... saying the constraints cannot be met
  Diverged,       // ... with non-finite numbers, or the back-end said it diverged
  Failed,         // any other end, including a back-end that claimed success without the verdict
};

template <>
struct EnumWords<StageStatus> {
  static constexpr const char* what = "stage status";
  static constexpr std::array<std::pair<StageStatus, const char*>, 6> words{{
      {StageStatus::Converged, "converged"},
      {StageStatus::MaxIterations, "max_iterations"},
      {StageStatus::TimeLimit, "time_limit"},
      {StageStatus::Infeasible, "infeasible"},
      {StageStatus::Diverged, "diverged"},
      {StageStatus::Failed, "failed"},
  }};
};

}  // namespace iss
