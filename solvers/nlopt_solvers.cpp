// Placeholder until this back-end lands: every call refuses, so the workbench reports it as such.
#include "nlopt_solvers.hpp"

namespace iss {
namespace {
SolverReport refused(Problem& p) {
  SolverReport r;
  r.x.resize(p.num_variables());
  p.start_point(r.x);
  r.exit = SolverExit::Refused;
  r.message = "back-end not built yet";
  return r;
}
}  // namespace
SolverReport solve_with_nlopt_slsqp(Problem& p, const SolverOptions&, const IterationObserver&) { return refused(p); }
SolverReport solve_with_nlopt_auglag(Problem& p, const SolverOptions&, const IterationObserver&) { return refused(p); }
}  // namespace iss
