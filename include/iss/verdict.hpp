#pragma once
// The workbench's own verdict on a returned point (docs/model.md, "When a stage counts as solved"):
// one rule for every back-end, computed from the point alone, never from a solver's word.
#include <span>
#include <string>
#include <vector>

#include "iss/problem.hpp"
#include "iss/stage_status.hpp"

namespace iss {

struct VerdictTolerances {
  double feasibility = 1e-9;  // largest constraint violation, m or rad
  double optimality = 1e-8;   // relative KKT residual
};

struct Verdict {
  double max_violation = 0;
  // |g + A^T lambda*|_inf / max(1, |g|_inf), lambda* the least-squares multipliers.
  double kkt_residual = 0;
  bool finite = true;
  bool feasible = false, stationary = false;
  bool converged() const { return finite && feasible && stationary; }
};

// Evaluates the problem at x. Equality rows only enter the stationarity test (this project's
// stages have no inequalities); all rows enter feasibility.
Verdict assess_point(Problem& problem, std::span<const double> x, const VerdictTolerances& tol = {});

// The stationarity residual g + A^T lambda* (n entries) from the gradient g and the Jacobian values
// (in the order of jacobian_structure), lambda* minimising its 2-norm over the rows with
// equality_row[k] (the others do not enter). Solved block by block, one block per connected group
// of rows; a block with at most dense_limit entries (variables x rows) by a dense rank-revealing
// QR, a larger one by SuiteSparseQR. assess_point's stationarity test is its max norm.
constexpr long kDenseLeastSquaresLimit = 4'000'000;
std::vector<double> stationarity_residual(int n, const std::vector<SparsityEntry>& jacobian_structure,
                                          std::span<const double> jacobian_values, std::span<const double> gradient,
                                          const std::vector<bool>& equality_row,
                                          long dense_limit = kDenseLeastSquaresLimit);

// Converged iff the verdict holds; otherwise the solver's limit or failure, and a solver that claims
// success without the verdict is Failed.
StageStatus stage_status(SolverExit exit, const Verdict& v);

}  // namespace iss
