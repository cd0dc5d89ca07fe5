#pragma once
// Our own augmented-Lagrangian driver, shared by two inner solvers:
//   L_A(x; lambda, rho) = f(x) + lambda . c(x) + rho/2 |c(x)|^2  (equality constraints).
//   ceres-al:      inner problem as a Ceres least-squares problem (energy residuals, constraint
//                  residuals sqrt(rho) (c + lambda/rho)), sparse normal Cholesky (SuiteSparse).
//   ceres-penalty: the same with lambda = 0 throughout: quadratic penalty with continuation on rho.
//   gsl-al:        inner problem minimised by GSL multimin vector_bfgs2.
// The driver solves in the problem's unit-free scales (Problem::scaling) when it suggests them, so
// its start penalty, penalty cap and every inner tolerance are the same numbers whatever units the
// scene is written in; its stopping tests stay in the caller's units (augmented_lagrangian.cpp).
#include <string>

#include "iss/problem.hpp"
#include "iss/solvers/config.hpp"

namespace iss {

enum class CeresLinearSolver { SparseNormalCholesky, DenseQr, DenseNormalCholesky };
enum class CeresTrustRegion { LevenbergMarquardt, Dogleg };

// Options of the three back-ends, read from SolverOptions::extra by these names (the Ceres ones only
// by ceres-al and ceres-penalty). Defaults are the tuned ones (studies/tuning.json, results/tuning/).
struct AugmentedLagrangianOptions {
  bool scaled = true;                 // "scaled": solve in the problem's unit-free numbers
  double rho0 = 0.0;                  // "rho0": start penalty, in the solved numbers; 0: the start rule
  double rho_max = 0.0;               // "rho_max": largest penalty; 0: the derived cap (rounding rule)
  double rho_growth = 10.0;           // "rho_growth": factor on rho when the violation did not fall enough
  int inner_max_iterations = 0;       // "inner_max_iterations": per subproblem; 0: 10 x max_iterations
  CeresLinearSolver linear_solver = CeresLinearSolver::SparseNormalCholesky;  // "linear_solver":
                                      //   sparse_normal_cholesky, dense_qr, dense_normal_cholesky
  CeresTrustRegion trust_region = CeresTrustRegion::LevenbergMarquardt;       // "trust_region":
                                      //   levenberg_marquardt, dogleg

  // The tuned defaults of each back-end (studies/tuning.json, results/tuning/selection.md): ceres-al
  // keeps the start rule with Ceres's dense QR inside; gsl-al starts at rho0 = 1 (in the unit-free
  // numbers); ceres-penalty keeps the start rule (no configuration of it converged a training stage).
  static AugmentedLagrangianOptions Defaults(const std::string& backend);
  // Starts from Defaults(backend); `ceres` says whether the Ceres keys are accepted.
  static AugmentedLagrangianOptions FromSolverOptions(const SolverOptions& options, const std::string& backend,
                                                      bool ceres, std::string* error);
  bool IsValid(std::string* error) const;
};

#if ISS_WITH_CERES
SolverReport solve_with_ceres_al(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
SolverReport solve_with_ceres_penalty(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
#endif
#if ISS_WITH_GSL
SolverReport solve_with_gsl_al(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
#endif

}  // namespace iss
