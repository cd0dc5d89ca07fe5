#pragma once
// Our own augmented-Lagrangian driver, shared by two inner solvers:
//   L_A(x; lambda, rho) = f(x) + lambda . c(x) + rho/2 |c(x)|^2  (equality constraints).
//   ceres-al:      inner problem as a Ceres least-squares problem (energy residuals, constraint
//                  residuals sqrt(rho) (c + lambda/rho)), sparse normal Cholesky (SuiteSparse).
//   ceres-penalty: the same with lambda = 0 throughout: quadratic penalty with continuation on rho.
//   gsl-al:        inner problem minimised by GSL multimin vector_bfgs2.
#include "iss/problem.hpp"
#include "iss/solvers/config.hpp"

namespace iss {

#if ISS_WITH_CERES
SolverReport solve_with_ceres_al(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
SolverReport solve_with_ceres_penalty(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
#endif
#if ISS_WITH_GSL
SolverReport solve_with_gsl_al(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
#endif

}  // namespace iss
