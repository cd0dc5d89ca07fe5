#pragma once
// Every back-end by name, Drake-style: one SolveFunction per name, `find_solver` picks. Only the
// back-ends this build has are listed (ISS_WITH_IPOPT, _NLOPT, _CERES, _GSL; config.hpp).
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
  // Safe to call from several threads at once on different problems (PipelineOptions::threads).
  bool reentrant = false;
};

const std::vector<SolverInfo>& all_solvers();
const SolverInfo* find_solver(const std::string& name);  // nullptr when unknown or not built
std::string solver_names(const std::string& separator = ", ");

// The project's back-ends this build leaves out, with the CMake option that builds each.
struct AbsentSolver {
  std::string name;
  std::string option;  // e.g. ISS_WITH_CERES
};
const std::vector<AbsentSolver>& absent_solvers();

// Why `name` is no back-end here, for messages: "unknown back-end 'x'; known: newton, ..." or
// "back-end 'ceres-al' is not part of this build (configure with -DISS_WITH_CERES=ON)".
std::string unknown_solver_message(const std::string& name);

}  // namespace iss
