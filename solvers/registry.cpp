#include "iss/solvers/registry.hpp"

#include "iss/solvers/augmented_lagrangian.hpp"
#include "iss/solvers/config.hpp"
#include "iss/solvers/ipopt_solver.hpp"
#include "iss/solvers/newton_solver.hpp"
#include "iss/solvers/nlopt_solvers.hpp"

namespace iss {

const std::vector<SolverInfo>& all_solvers() {
  static const std::vector<SolverInfo> list = {
#if ISS_WITH_IPOPT
      {"ipopt-lbfgs", "Ipopt 3.11.9 interior point, limited-memory quasi-Newton Hessian (the paper's method), MUMPS "
                      "(not the paper's HSL MA27)",
       false, false,
       [](Problem& p, const SolverOptions& o, const IterationObserver& obs) { return solve_with_ipopt(p, o, obs, false); },
       false},
      {"ipopt-exact", "Ipopt 3.11.9 interior point with the exact Hessian of the Lagrangian, MUMPS, in the problem's "
                      "unit-free scales (user-scaling)", true, false,
       [](Problem& p, const SolverOptions& o, const IterationObserver& obs) { return solve_with_ipopt(p, o, obs, true); },
       false},
#endif
      {"newton", "our sparse Newton-KKT SQP with exact Hessian", true, false, solve_with_newton, true},
#if ISS_WITH_NLOPT
      {"nlopt-slsqp", "NLopt 2.7 LD_SLSQP (dense SQP), in the problem's unit-free scales", false, false,
       solve_with_nlopt_slsqp, false},
      {"nlopt-auglag", "NLopt 2.7 AUGLAG_EQ (AUGLAG with inequalities), gradient-based inner optimiser, in the "
                       "problem's unit-free scales", false, false, solve_with_nlopt_auglag, false},
#endif
#if ISS_WITH_CERES
      {"ceres-al", "our augmented Lagrangian, inner Ceres least squares (sparse normal Cholesky), in the problem's "
                   "unit-free scales", false, true, solve_with_ceres_al, false},
      {"ceres-penalty", "quadratic penalty with continuation, inner Ceres least squares, in the problem's unit-free "
                        "scales", false, true, solve_with_ceres_penalty, false},
#endif
#if ISS_WITH_GSL
      {"gsl-al", "our augmented Lagrangian, inner GSL multimin vector_bfgs2, in the problem's unit-free scales", false,
       false, solve_with_gsl_al, false},
#endif
  };
  return list;
}

const std::vector<AbsentSolver>& absent_solvers() {
  static const std::vector<AbsentSolver> list = {
#if !ISS_WITH_IPOPT
      {"ipopt-lbfgs", "ISS_WITH_IPOPT"},
      {"ipopt-exact", "ISS_WITH_IPOPT"},
#endif
#if !ISS_WITH_NLOPT
      {"nlopt-slsqp", "ISS_WITH_NLOPT"},
      {"nlopt-auglag", "ISS_WITH_NLOPT"},
#endif
#if !ISS_WITH_CERES
      {"ceres-al", "ISS_WITH_CERES"},
      {"ceres-penalty", "ISS_WITH_CERES"},
#endif
#if !ISS_WITH_GSL
      {"gsl-al", "ISS_WITH_GSL"},
#endif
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

std::string unknown_solver_message(const std::string& name) {
  for (const auto& a : absent_solvers())
    if (a.name == name) return "back-end '" + name + "' is not part of this build (configure with -D" + a.option + "=ON)";
  return "unknown back-end '" + name + "'; known: " + solver_names();
}

}  // namespace iss
