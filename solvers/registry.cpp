#include "iss/solvers/registry.hpp"

#include "iss/solvers/augmented_lagrangian.hpp"
#include "iss/solvers/ipopt_solver.hpp"
#include "iss/solvers/newton_solver.hpp"
#include "iss/solvers/nlopt_solvers.hpp"

namespace iss {

const std::vector<SolverInfo>& all_solvers() {
  static const std::vector<SolverInfo> list = {
      {"ipopt-lbfgs", "Ipopt 3.11.9 interior point, limited-memory quasi-Newton Hessian (the paper's method), MUMPS "
                      "(not the paper's HSL MA27)",
       false, false,
       [](Problem& p, const SolverOptions& o, const IterationObserver& obs) { return solve_with_ipopt(p, o, obs, false); }},
      {"ipopt-exact", "Ipopt 3.11.9 interior point with the exact Hessian of the Lagrangian, MUMPS, in the problem's "
                      "unit-free scales (user-scaling)", true, false,
       [](Problem& p, const SolverOptions& o, const IterationObserver& obs) { return solve_with_ipopt(p, o, obs, true); }},
      {"newton", "our sparse Newton-KKT SQP with exact Hessian", true, false, solve_with_newton},
      {"nlopt-slsqp", "NLopt 2.7 LD_SLSQP (dense SQP), in the problem's unit-free scales", false, false,
       solve_with_nlopt_slsqp},
      {"nlopt-auglag", "NLopt 2.7 AUGLAG_EQ (AUGLAG with inequalities), gradient-based inner optimiser, in the "
                       "problem's unit-free scales", false, false, solve_with_nlopt_auglag},
      {"ceres-al", "our augmented Lagrangian, inner Ceres least squares (sparse normal Cholesky), in the problem's "
                   "unit-free scales", false, true, solve_with_ceres_al},
      {"ceres-penalty", "quadratic penalty with continuation, inner Ceres least squares, in the problem's unit-free "
                        "scales", false, true, solve_with_ceres_penalty},
      {"gsl-al", "our augmented Lagrangian, inner GSL multimin vector_bfgs2, in the problem's unit-free scales", false,
       false, solve_with_gsl_al},
  };
  return list;
}

const SolverInfo* find_solver(const std::string& name) {
  for (const auto& s : all_solvers())
    if (s.name == name) return &s;
  return nullptr;
}

std::string solver_names(const std::string& sep) {
  std::string out;
  for (const auto& s : all_solvers()) out += (out.empty() ? "" : sep) + s.name;
  return out;
}

}  // namespace iss
