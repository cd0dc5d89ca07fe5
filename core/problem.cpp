#include "problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace iss {

void Problem::variable_bounds(std::span<double> lo, std::span<double> hi) const {
  std::fill(lo.begin(), lo.end(), -std::numeric_limits<double>::infinity());
  std::fill(hi.begin(), hi.end(), std::numeric_limits<double>::infinity());
}

void Problem::constraint_bounds(std::span<double> cl, std::span<double> cu) const {
  std::fill(cl.begin(), cl.end(), 0.0);
  std::fill(cu.begin(), cu.end(), 0.0);
}

const std::vector<SparsityEntry>& Problem::hessian_structure() const {
  static const std::vector<SparsityEntry> none;
  return none;
}

void Problem::hessian_values(std::span<const double>, double, std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem provides no Hessian");
}

void Problem::energy_residuals(std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem offers no least-squares form of its energy");
}

const std::vector<SparsityEntry>& Problem::energy_residual_jacobian_structure() const {
  static const std::vector<SparsityEntry> none;
  return none;
}

void Problem::energy_residual_jacobian_values(std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem offers no least-squares form of its energy");
}

const char* to_string(SolverExit e) {
  switch (e) {
    case SolverExit::Success: return "success";
    case SolverExit::IterationLimit: return "max_iterations";
    case SolverExit::TimeLimit: return "time_limit";
    case SolverExit::Infeasible: return "infeasible";
    case SolverExit::Diverged: return "diverged";
    case SolverExit::Failure: return "failed";
    case SolverExit::Refused: return "refused";
  }
  return "failed";
}

double max_violation(std::span<const double> c, std::span<const double> cl, std::span<const double> cu) {
  double v = 0.0;
  for (size_t k = 0; k < c.size(); ++k) {
    if (!std::isfinite(c[k])) return std::numeric_limits<double>::infinity();
    v = std::max({v, cl[k] - c[k], c[k] - cu[k]});
  }
  return v;
}

}  // namespace iss
