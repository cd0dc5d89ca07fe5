#pragma once
// The workbench's own verdict on a returned point (docs/model.md, "When a stage counts as solved"):
// one rule for every back-end, computed from the point alone, never from a solver's word.
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "iss/problem.hpp"
#include "iss/stage_status.hpp"

namespace iss {

struct VerdictTolerances {
  double feasibility = 1e-9;    // largest constraint violation, m or rad
  double stationarity = 1e-10;  // the stationarity measure below (docs/verdict.md)
};

// The verdict's stationarity measure (docs/verdict.md): at point x of a problem with exact Hessians
// and equality constraints, the energy that Newton's model on the constraints' tangent space says the
// point can still lose, relative to its energy. With lambda the least-squares multipliers,
// r = g + A^T lambda, H the Hessian of the Lagrangian at lambda and dx solving
//     [ H  A^T ] [dx]   [-r]
//     [ A   0  ] [y ] = [ 0],
// measure = (|r . dx| / 2 + |lambda . (c - cl)|) / |f|: the tangential Newton step's predicted
// decrease plus the multipliers' price of the remaining violation (n rows each within tolerance can
// be worth much energy together). For a point moved off a minimum by a small feasible displacement
// it is the relative energy that displacement costs, in any coordinates. Computed in the problem's
// unit-free scales when it suggests them; the coordinates matter only for rounding.
struct Stationarity {
  bool computed = false;  // false: no Hessian, an inequality, a singular KKT matrix or non-finite values
  double measure = std::numeric_limits<double>::infinity();
  double energy_decrease = std::numeric_limits<double>::infinity();  // the numerator, the problem's units
  // What rounding alone gives the measure (relative, like it): the gradient's evaluation (eps times
  // the magnitudes of the terms each component sums, Problem::gradient_term_magnitudes, with
  // pseudo-random signs) plus the energy the stored point's rounding costs (1/2 sum H_ii rho_i^2,
  // rho from Problem::representation_rounding). NaN where the problem offers neither.
  double floor = std::numeric_limits<double>::quiet_NaN();
  // The KKT matrix has n positive and m negative eigenvalues: the reduced Hessian is positive
  // definite, a strict local minimum if the point is stationary.
  bool minimum = false;
};
Stationarity newton_stationarity(Problem& problem, std::span<const double> x);

struct Verdict {
  double max_violation = 0;
  // |g + A^T lambda*|_inf / max(1, |g|_inf), lambda* the least-squares multipliers: reported for
  // comparison with the literature; its rounding floor grows with the edge count, so it does not
  // decide (docs/verdict.md).
  double kkt_residual = 0;
  Stationarity stationarity;
  bool finite = true;
  bool feasible = false, stationary = false;
  // Second order (docs/verdict.md, "Second order"): Minimum when the KKT inertia of the stationarity
  // measure says the reduced Hessian is positive definite; where it does not, assess_stage decides
  // from the dense reduced Hessian's eigenvalues on stages small enough for them (Minimum or
  // NotMinimum: a saddle or a degenerate point), and leaves larger ones Unchecked, judged at first
  // order only (the inertia of a badly conditioned KKT matrix is not reliable in double precision).
  enum class SecondOrder { Unchecked, Minimum, NotMinimum };
  SecondOrder second_order = SecondOrder::Unchecked;
  bool converged() const { return finite && feasible && stationary && second_order != SecondOrder::NotMinimum; }
};

// Evaluates the problem at x: feasibility and the KKT residual from `problem`, the stationarity
// measure from `measured` at measured_x (the same point in a parametrisation with exact Hessians),
// or from `problem` itself when it has them. Without either the point is not stationary. Equality
// rows only enter the stationarity tests (this project's stages have no inequalities); all rows
// enter feasibility.
Verdict assess_point(Problem& problem, std::span<const double> x, const VerdictTolerances& tol = {},
                     Problem* measured = nullptr, std::span<const double> measured_x = {});

// The stationarity residual g + A^T lambda* (n entries) from the gradient g and the Jacobian values
// (in the order of jacobian_structure), lambda* minimising its 2-norm over the rows with
// equality_row[k] (the others do not enter). Solved block by block, one block per connected group
// of rows; a block with at most dense_limit entries (variables x rows) by a dense rank-revealing
// QR, a larger one by SuiteSparseQR. assess_point's stationarity test is its max norm. The dense
// QR costs variables x rows^2: the limit keeps it to blocks of a few strands of a few dozen edges
// (a millisecond), so that a connected weave of hundreds of crossings is never solved densely.
constexpr long kDenseLeastSquaresLimit = 40'000;
std::vector<double> stationarity_residual(int n, const std::vector<SparsityEntry>& jacobian_structure,
                                          std::span<const double> jacobian_values, std::span<const double> gradient,
                                          const std::vector<bool>& equality_row,
                                          long dense_limit = kDenseLeastSquaresLimit);

// Converged iff the verdict holds; otherwise the solver's limit or failure, and a solver that claims
// success without the verdict is Failed.
StageStatus stage_status(SolverExit exit, const Verdict& v);

}  // namespace iss
