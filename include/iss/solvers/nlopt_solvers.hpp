#pragma once
// NLopt 2.7 back-ends on an iss::Problem.
//   nlopt-slsqp:  LD_SLSQP, equalities as one vector-valued constraint. Dense: refuses problems with
//                 more than kSlsqpMaxVariables variables instead of exhausting the machine.
//   nlopt-auglag: AUGLAG_EQ with LD_LBFGS inside, inner and outer stopping tolerances set explicitly.
#include "iss/problem.hpp"

namespace iss {

// Measured on the 2-core CI machine, one SLSQP iteration: 0.29 s at 300 variables, 1.6 s at 600,
// 21 s at 1200, 341 s at 1998 (cubic). 600 keeps one iteration near a second.
inline constexpr int kSlsqpMaxVariables = 600;

SolverReport solve_with_nlopt_slsqp(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
SolverReport solve_with_nlopt_auglag(Problem& problem, const SolverOptions& options, const IterationObserver& observer);

}  // namespace iss
