#pragma once
// A requested accuracy (docs/accuracy.md, "iss solve --accuracy"): the pipeline on nested levels n,
// 2n, 4n ... (every strand's edges doubled alike, each level warm-started from the one before), with
// Richardson extrapolation of each stage's energy over the finest levels, stopping when the finest
// level's estimated total relative error is within the target in every stage.
#include <span>
#include <string>

#include "iss/pipeline.hpp"

namespace iss {

// Richardson extrapolation of energies E_0, E_1, ... at edge counts that double (coarsest first),
// from the finest four: the observed orders p = log2((E_a - E_b) / (E_b - E_c)) of the last two
// triples, the limit E_inf = E_c + (E_c - E_b) / (2^p - 1) of the finest triple, and its
// uncertainty, the change from the extrapolation one level coarser. Asymptotic when both orders are
// finite and positive and agree within kOrderAgreement: a smooth error C h^p shows the same p on
// every triple; otherwise no estimate is trusted.
inline constexpr double kOrderAgreement = 0.25;
struct RichardsonEstimate {
  bool asymptotic = false;
  double limit = 0, order = 0, previous_order = 0, uncertainty = 0;
};
// Needs at least 4 energies (std::invalid_argument otherwise).
RichardsonEstimate richardson(std::span<const double> energies);

struct AccuracyOptions {
  double target = 1e-4;  // relative total error asked for in every stage, in (0, 1)
  int max_levels = 6;    // budget: at most this many levels (n ... 2^(max_levels - 1) n), at least 4
  bool IsValid(std::string* why = nullptr) const;
};

struct AccuracyRun {
  PipelineResult result;  // the finest level's, with result.accuracy set
  bool reached = false;   // every stage asymptotic and within the target
  std::string message;    // why not, when not
};

// Runs the levels from the scene's own edge counts upwards until the target is reached in every
// stage or the budget is spent. Every level must converge by the verdict (a level that does not ends
// the run, not reached). The result's stage costs are the finest level's.
AccuracyRun run_accuracy_pipeline(const Scene& scene, const std::string& solver_name, const SolveFunction& solve,
                                  const PipelineOptions& options, const AccuracyOptions& accuracy);

}  // namespace iss
