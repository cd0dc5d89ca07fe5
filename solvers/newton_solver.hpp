#pragma once
// `newton`: our own line-search SQP (Newton's method on the KKT conditions) with the exact Hessian of
// the Lagrangian, for equality-constrained problems without variable bounds.
//
// Each iteration factorises the sparse, quasi-definite KKT matrix
//     [ H + dw I    A^T   ]
//     [ A         -dc I   ]
// with a sparse LDL^T (Eigen SimplicialLDLT, AMD ordering analysed once), checks its inertia
// (n positive, m negative pivots) and raises dw until it is right (IPOPT-style). dc > 0 is small and
// fixed; iterative refinement against the unregularised matrix (dc = 0) removes its effect on the
// step whenever A has full row rank. Steps are globalised by Armijo backtracking on the l1 exact
// penalty merit f + nu |c - cl|_1 with a second-order correction against the Maratos effect.
//
// Options read from SolverOptions::extra (all optional):
//   newton_delta_c        regularisation of the constraint block, relative to max|A|^2 / max|H| (1e-8)
//   newton_max_delta_w    largest Hessian shift before giving up, relative to max|H| (1e20)
#include "problem.hpp"

namespace iss {

SolverReport solve_with_newton(Problem& problem, const SolverOptions& options, const IterationObserver& observer);

}  // namespace iss
