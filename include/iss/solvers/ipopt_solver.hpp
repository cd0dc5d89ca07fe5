#pragma once
// Ipopt 3.11 (Debian's 3.11.9, MUMPS linear solver, not the HSL MA27 the paper used) on an iss::Problem.
//   ipopt-lbfgs: hessian_approximation limited-memory, the paper's quasi-Newton method.
//   ipopt-exact: the exact Hessian of the Lagrangian from Problem::hessian_values, and the problem's
//                unit-free scales (Problem::scaling) as Ipopt's user scaling when it suggests them.
#include <map>
#include <string>

#include "iss/problem.hpp"

namespace iss {

// Ipopt's nlp_scaling_method: its own gradient-based scaling, the problem's unit-free scales
// (Problem::scaling, as user-scaling; when the problem suggests none, Ipopt's default), or none.
enum class IpoptScaling { GradientBased, Problem, None };
enum class IpoptMuStrategy { Monotone, Adaptive };
enum class IpoptLimitedMemoryInitialization { Scalar1, Scalar2, Constant };

// Options of both Ipopt back-ends, read from SolverOptions::extra. The typed ones below by Ipopt's own
// names; any other key must be an Ipopt option (typed and range-checked by Ipopt's registry) and is
// passed on as it is; an unknown name or a bad value is refused before anything runs.
// The member initialisers are Ipopt's own defaults; Defaults(exact_hessian), which FromSolverOptions
// starts from, holds the tuned ones (studies/tuning.json, results/tuning/).
// Tuned defaults: ipopt-exact user-scaling (the problem's) and mu_strategy adaptive; ipopt-lbfgs
// gradient-based, monotone, limited_memory_max_history 6, limited_memory_initialization scalar2.
struct IpoptOptions {
  IpoptScaling scaling = IpoptScaling::GradientBased;  // "nlp_scaling_method": gradient-based,
                                                       //   user-scaling (the problem's), none
  IpoptMuStrategy mu_strategy = IpoptMuStrategy::Monotone;  // "mu_strategy": monotone, adaptive
  int limited_memory_max_history = 6;                  // "limited_memory_max_history" (ipopt-lbfgs);
                                                       //   SolverOptions::lbfgs_history overrides when > 0
  IpoptLimitedMemoryInitialization limited_memory_initialization =  // "limited_memory_initialization"
      IpoptLimitedMemoryInitialization::Scalar1;                    //   scalar1, scalar2, constant
  std::map<std::string, std::string> passthrough;      // every other Ipopt option, by Ipopt's name

  static IpoptOptions Defaults(bool exact_hessian);
  static IpoptOptions FromSolverOptions(const SolverOptions& options, bool exact_hessian, std::string* error);
  bool IsValid(std::string* error) const;
};

SolverReport solve_with_ipopt(Problem& problem, const SolverOptions& options, const IterationObserver& observer,
                              bool exact_hessian);

}  // namespace iss
