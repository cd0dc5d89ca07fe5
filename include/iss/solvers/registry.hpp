#pragma once
// Every back-end by name, Drake-style: one SolveFunction per name, `find_solver` picks.
#include <string>
#include <vector>

#include "iss/problem.hpp"

namespace iss {

struct SolverInfo {
  std::string name;
  std::string description;
  bool needs_hessian = false;            // uses Problem::hessian_values
  bool needs_energy_residuals = false;   // uses the least-squares form of the energy
  SolveFunction solve;
};

const std::vector<SolverInfo>& all_solvers();
const SolverInfo* find_solver(const std::string& name);  // nullptr when unknown
std::string solver_names(const std::string& separator = ", ");

}  // namespace iss
