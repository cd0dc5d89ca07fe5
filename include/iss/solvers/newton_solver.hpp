#pragma once
// `newton`: our own line-search SQP (Newton's method on the KKT conditions) with the exact Hessian of
// the Lagrangian, for equality-constrained problems without variable bounds (docs/newton.md).
//
// Each iteration factorises the sparse KKT matrix by LDL^T without pivoting (iss::KktSystem), with an
// inertia-correcting Hessian shift, and globalises the step by backtracking on the l1 penalty merit
// with a second-order correction. It stops when the violation is at most constraint_tolerance and the
// verdict's stationarity measure (the relative energy Newton's model still predicts can be lost,
// docs/verdict.md) at most tolerance; both are the numbers the workbench recomputes from the
// returned point. It works in the problem's unit-free scales when the problem suggests them.
//
// Options (SolverOptions::extra, docs/newton.md): newton_delta_c, newton_max_delta_w,
// newton_max_initial_multiplier, newton_scaling. Unknown keys or non-numeric values are refused.
#include <limits>
#include <string>
#include <vector>

#include "iss/kkt_system.hpp"
#include "iss/problem.hpp"

namespace iss {

// What `newton` reports beyond SolverReport, in SolverReport::details.
struct NewtonDetails {
  std::vector<double> stationarity;   // the verdict's measure at every iterate (infinity: wrong inertia)
  std::vector<double> kkt_residuals;  // |g + A^T l|_inf / max(1, |g|_inf) at every iterate, caller's units
  int inertia_corrections = 0;        // iterations that needed a Hessian shift
  int second_order_corrections = 0, backtracks = 0;
  int regularised_steps = 0;          // steps whose refinement did not remove dc's effect
  int factorizations = 0, solves = 0;
  int dense_rows = 0;                 // constraint rows the factorisation eliminates last
  bool zero_start_multipliers = false;
  double delta_c = 0;
  // Where the time went, s.
  double setup_s = 0, factorization_s = 0, solve_s = 0;
  double energy_and_constraints_s = 0, gradient_and_jacobian_s = 0, hessian_s = 0;
};

// newton's own options, read from SolverOptions::extra by name (docs/newton.md).
struct NewtonOptions {
  // newton_delta_c: regularisation of the constraint block, relative to max|A|^2 / max|H|.
  double delta_c = 1e-4;
  // newton_max_delta_w: largest Hessian shift before giving up, relative to max|H|.
  double max_delta_w = 1e20;
  // newton_max_initial_multiplier: least-squares start multipliers larger than this (max norm, in the
  // solved numbers) are replaced by zero. NaN: 100 when the problem suggests unit-free scales, else
  // infinity (kept).
  double max_initial_multiplier = std::numeric_limits<double>::quiet_NaN();
  // newton_scaling: solve in the problem's suggested unit-free scales (1) or its own numbers (0).
  bool scaling = true;
  // newton_factorisation: the KKT matrix's numeric factorisation (kkt_system.hpp): "automatic" (by
  // the symbolic analysis), "simplicial" or "supernodal" (whose variables may be in a nested-dissection
  // order instead of AMD's).
  KktFactorisation factorisation = KktFactorisation::Automatic;

  // From SolverOptions::extra; false with a message naming the key for an unknown key or a value that
  // is not a number in its range.
  static bool parse(const SolverOptions& options, NewtonOptions& out, std::string& error);
  bool is_valid(std::string& error) const;
};

SolverReport solve_with_newton(Problem& problem, const SolverOptions& options, const IterationObserver& observer);

}  // namespace iss
