#pragma once
// `newton`: our own line-search SQP (Newton's method on the KKT conditions) with the exact Hessian of
// the Lagrangian, for equality-constrained problems without variable bounds.
//
// Each iteration factorises the sparse KKT matrix
//     [ H + dw I    A^T   ]
//     [ A         -dc I   ]
// with a sparse LDL^T without pivoting (Eigen SimplicialLDLT; elimination order fixed once: all
// constraint nodes first, then an AMD order of the variables on the pattern of H + A^T A, so the
// pivots are -dc and then those of H + dw I + A^T A / dc, positive definite exactly when K has the
// right inertia), checks the inertia (n positive, m negative pivots) and raises dw until it is right
// (IPOPT-style growth), then brackets the smallest admissible dw to a factor 8 by geometric bisection
// and takes 1.5 times its upper end (an overshooting shift shortens the step and inflates the step's
// multipliers, which can make the next Hessian of the Lagrangian more indefinite). On stage III of
// the case study the shifts answer the energy itself: on variant 2 the smallest admissible shift of
// the energy's Hessian alone equals the Lagrangian's (to a factor 2) at 12 of the 15 iterations that
// needed one when it took 27 iterations (the strands pass through unstable shapes on their way to the interlaced one). No variant
// of the bracket (factor 1.5 to 4), the overshoot (1.05 to 2), a residual-proportional extra shift,
// least-squares or shift-free multipliers, a non-monotone merit, or a curvature test instead of the
// inertia, brought its 27 iterations under 20 without costing the other scenes as many (measured;
// closing note of issue #6); the bracket 8 and overshoot 1.5 now in use (a grid on the seven scenes
// and the perturbed stress starts; newton_solver.cpp) bring it to 24. Nor did a Levenberg-Marquardt-
// like floor on the next shift after a backtracked step (c kappa (1/alpha - 1), kappa the curvature
// along the step, c = 0.25-2): 129-146 stage III iterations in all against 125 then, v2 27-30; nor
// the full multiplier step after a backtracked primal one (l + dl instead of l + alpha dl): 125
// against 120 now, v2 25. Measured on the seven scenes and the 288 perturbed stress stages, none
// adopted: a trust-region-like retry of short backtracked steps with a larger shift (114-133 in
// all, v2 22-27, 3-9 % more factorisations), an arc search x + a dx + a^2 p with the second-order
// correction p (119, v2 22), step doubling on shifted steps (121, v2 26), a Marquardt-scaled shift
// dw diag|H| (worse, perturbed failures). Chord steps (up to 5 more KKT solves per iteration with the
// same factorisation and Hessian, new g, J, c) bring the Newton iterations to 88 in all and v2 to
// 16, but each replaces only a fifth of an iteration's work: the solver's own time stayed 76 ms on
// the seven scenes; they would move the count, not the time. On v2 the largest stationarity
// residual sits on one strand's y components throughout the slow middle phase: a curved valley
// that straight steps in this parametrisation overshoot, whatever the globalisation. Both exact-
// Hessian back-ends first climb far above the final energy (v2: newton to 330 J at its second
// iteration, ipopt-exact to 1339 J at its first, against 134.6 and 135.8 J at the end) and spend
// the rest relaxing along the constraints. Four more, measured on the seven scenes (stage III in
// all, against 120 and v2 24), none adopted: a More-Sorensen curvilinear search x + a^2 dx + a d
// along a direction of negative curvature from the wrong-inertia factorisation (d = L^-T e_k, k the
// most negative variable pivot, scaled to 0.25-2 |dx|): 127-165, v2 25-33; re-basing the reference
// frames at every accepted iterate (steps in frames transported from the current point, as Discrete
// Viscous Threads does per time step; Problem would need a re-base hook): 119, v2 25, stages I and II
// 350 against 329; each vertex stencil's 11 x 11 energy Hessian projected to positive semidefinite
// wherever the exact one needs a shift: 138, v2 24 (always projected: 367); and a constraint
// target shrunk by sigma per iteration (steps towards c = sigma^k c(x0), the minimum-energy path to
// feasibility): sigma 0.1, 0.25, 0.5, 0.7 took 125, 133, 233, 447, v2 27, 25, 34, 65. Four more,
// same measure, none adopted: projecting every trial point onto c = cl (1-4 Gauss-Newton steps,
// min-norm: a feasible path) took 208 with 4 steps, v2 49, and 1 or 2 steps left 5 or 1 stage III
// unconverged; scaling the angles by 0.1-10 against the positions' 1/L (today 1): 123-159, v2
// 24-30; flipping the wrong-sign pivots of the unshifted LDL^T (|d|, floored: a saddle-free step)
// fails outright (7 of 21 stages converged; most likely because this LDL^T does not pivot, so its
// L is unbounded where a pivot nears zero and L|D|L^T is far from K; not examined further);
// choosing, on each shifted iteration, the best of several shifts (1.05-12 times the bracket's upper
// end, each line-searched, the lowest merit kept): 123-125, v2 25-29, with 2-3 times the
// factorisations.
// dc > 0 is small and fixed; iterative refinement against the unregularised matrix (dc = 0) removes
// its effect on the step whenever A has full row rank (up to an inexact-Newton forcing term
// min(1e-8, KKT residual)). Steps are globalised by Armijo backtracking on the l1 exact
// penalty merit f + nu |c - cl|_1 with a second-order correction against the Maratos effect.
//
// When the problem suggests scale factors (Problem::scaling) the iteration runs on the ScaledProblem:
// steps, shifts, the merit and its penalty are then the same numbers whatever units the problem is
// written in (measured: the case study in metres and in millimetres takes the same iterates). The
// stopping tests below stay in the caller's units, the ones the workbench's verdict uses; histories
// report energy and violation in them too.
//
// Stops with Success when max |c - cl| <= constraint_tolerance and |g + A^T l|_inf / max(1, |g|_inf)
// <= tolerance at the current multipliers l. The message ends with the per-iteration KKT residual
// max of those two numbers ("...; KKT residuals: 4.4e+00 ... 3.0e-11"), the last 25 at most.
// It stops with Failure and a message "stopped at the rounding floor ..." (the measured residual, the
// best one and the estimated floor) when the iterate is feasible, its stationarity residual is below
// the floor estimate eps |H| |x| / max(1, |g|) (|H| the largest absolute row sum of the Hessian of the
// Lagrangian) and the best residual has not halved for three iterations, or the line search fails
// there: stiff rods with many edges cannot reach 1e-10 in double precision. Each IterationRecord
// carries the stationarity residual in kkt_residual. The l1 penalty follows the multipliers both up
// and down (reset to 1.1x what the step needs once it is 10x above it); on steps with a Hessian
// shift only the descent condition sets it, not the (shift-inflated) multipliers. The message also
// gives the time spent in the problem's evaluations (f and c, g and J, Hessian) and in all.
// SolverOptions::verbose prints one line per iteration to stderr.
//
// Options read from SolverOptions::extra (all optional):
//   newton_delta_c        regularisation of the constraint block, relative to max|A|^2 / max|H| (1e-4:
//                         smaller values make A^T A / dc swamp H in the LDL^T, whose rounding then
//                         wrecks the soft directions of stiff rods; refinement removes dc's effect)
//   newton_max_delta_w    largest Hessian shift before giving up, relative to max|H| (1e20)
//   newton_max_initial_multiplier
//                         least-squares start multipliers larger than this (max norm, in the solved
//                         numbers) are replaced by zero, as Ipopt's constr_mult_init_max does (100 in
//                         the unit-free numbers of a problem that suggests scales; else inf, i.e. kept)
//   newton_scaling        0 to solve in the problem's own numbers, ignoring its suggested scales (1)
#include "iss/problem.hpp"

namespace iss {

SolverReport solve_with_newton(Problem& problem, const SolverOptions& options, const IterationObserver& observer);

}  // namespace iss
