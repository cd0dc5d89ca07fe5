#pragma once
// Ipopt 3.11 (Debian, MUMPS linear solver) on an iss::Problem.
//   ipopt-lbfgs: hessian_approximation limited-memory, the paper's quasi-Newton method.
//   ipopt-exact: the exact Hessian of the Lagrangian from Problem::hessian_values, and the problem's
//                unit-free scales (Problem::scaling) as Ipopt's user scaling when it suggests them.
#include "iss/problem.hpp"

namespace iss {

SolverReport solve_with_ipopt(Problem& problem, const SolverOptions& options, const IterationObserver& observer,
                              bool exact_hessian);

}  // namespace iss
