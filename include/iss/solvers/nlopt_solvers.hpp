#pragma once
// NLopt 2.7 back-ends on an iss::Problem.
//   nlopt-slsqp:  LD_SLSQP, equalities as one vector-valued constraint. Dense: refuses problems with
//                 more than kSlsqpMaxVariables variables instead of exhausting the machine.
//   nlopt-auglag: AUGLAG_EQ (AUGLAG with inequality rows) around an unconstrained gradient-based
//                 inner optimiser, inner and outer stopping tolerances set explicitly (NLopt sets none).
//
// What the adapters add to NLopt, and why (docs/peers.md has the measurements):
//   - the problem's unit-free scales (Problem::scaling, solved through ScaledProblem) when it
//     suggests them: AUGLAG's start penalty (10 on a feasible start, NLopt's auglag.c) and every
//     absolute tolerance are then numbers of the right size whatever units the scene is in;
//     equality tolerances stay the caller's constraint_tolerance, row by row in the caller's units;
//   - SLSQP's ftol_rel / xtol_rel are tested by the adapter, at feasible iterates only, wherever the
//     stationarity stop below applies: NLopt 2.7.1 applies them after every line search, feasible
//     or not, and so stopped SLSQP after one short step far from feasibility;
//   - on equality-only problems without bounds, a stationarity stop: at a feasible iterate (SLSQP:
//     every evaluation with a gradient; AUGLAG: every outer iterate) the relative residual
//     |g + A^T lambda|_inf / max(1, |g|_inf) with least-squares multipliers lambda (verdict.hpp), in
//     the caller's units, at most SolverOptions::tolerance ends the solve with Success at that point.
//     NLopt has no optimality test of its own (SLSQP runs with acc = 0), and relative energy
//     changes say nothing about a KKT residual of 1e-8 (the energy is exact to 1e-11 at 1e-3);
//   - the returned point is never silently the start: where NLopt hands back its start point after
//     the adapter saw it move (AUGLAG drops a failed inner run's point, auglag.c), the adapter
//     returns its last iterate (SLSQP: last evaluation with a gradient; AUGLAG: last outer iterate)
//     and the message says so.
#include <string>

#include "iss/problem.hpp"

namespace iss {

// Measured on the 2-core CI machine, one SLSQP iteration: 0.29 s at 300 variables, 1.6 s at 600,
// 21 s at 1200, 341 s at 1998 (cubic). 600 keeps one iteration near a second.
inline constexpr int kSlsqpMaxVariables = 600;

// nlopt-slsqp options, read from SolverOptions::extra by these names. Defaults are the tuned ones
// (studies/tuning.json, results/tuning/).
struct NloptSlsqpOptions {
  bool scaled = true;             // "scaled": solve in the problem's unit-free numbers when it suggests them
  double ftol_rel = 1e-15;        // "ftol_rel": stop at a feasible iterate whose energy changed by less (relative)
  double xtol_rel = 0.0;          // "xtol_rel": likewise for the step, relative to x
  bool stationarity_stop = true;  // "stationarity_stop": the adapter's KKT stop (see above)
  double stationarity_tolerance = 0.0;   // "stationarity_tolerance": its tolerance; 0: SolverOptions::tolerance

  static NloptSlsqpOptions FromSolverOptions(const SolverOptions& options, std::string* error);
  bool IsValid(std::string* error) const;
};

// Gradient-based unconstrained inner optimisers of AUGLAG (NLopt names without the LD_ prefix).
enum class NloptInner { Lbfgs, TnewtonPrecondRestart, TnewtonPrecond, Tnewton, Var2, Ccsaq, Mma };
const char* to_string(NloptInner a);

// nlopt-auglag options, read from SolverOptions::extra by these names. Defaults are the tuned ones.
struct NloptAuglagOptions {
  bool scaled = true;                          // "scaled"
  NloptInner inner = NloptInner::TnewtonPrecondRestart;  // "inner": lbfgs, tnewton_precond_restart,
                                               //   tnewton_precond, tnewton, var2, ccsaq, mma
  double inner_ftol_rel = 1e-12;               // "inner_ftol_rel": relative change of the augmented
                                               //   Lagrangian ending one subproblem
  double inner_xtol_rel = 1e-12;               // "inner_xtol_rel"
  int inner_vector_storage = 6;                // "inner_vector_storage": L-BFGS/TNEWTON/VAR2 memory; 0: NLopt's
                                               //   default (or SolverOptions::lbfgs_history when set)
  double ftol_rel = 0.0;                       // "ftol_rel": AUGLAG's own outer test (feasible iterates only)
  double xtol_rel = 0.0;                       // "xtol_rel"
  bool stationarity_stop = true;               // "stationarity_stop"
  double stationarity_tolerance = 0.0;         // "stationarity_tolerance"; 0: SolverOptions::tolerance

  static NloptAuglagOptions FromSolverOptions(const SolverOptions& options, std::string* error);
  bool IsValid(std::string* error) const;
};

SolverReport solve_with_nlopt_slsqp(Problem& problem, const SolverOptions& options, const IterationObserver& observer);
SolverReport solve_with_nlopt_auglag(Problem& problem, const SolverOptions& options, const IterationObserver& observer);

}  // namespace iss
