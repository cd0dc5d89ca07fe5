// Placeholder until this back-end lands: every call refuses, so the workbench reports it as such.
#include "augmented_lagrangian.hpp"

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
SolverReport solve_with_ceres_al(Problem& p, const SolverOptions&, const IterationObserver&) { return refused(p); }
SolverReport solve_with_ceres_penalty(Problem& p, const SolverOptions&, const IterationObserver&) { return refused(p); }
SolverReport solve_with_gsl_al(Problem& p, const SolverOptions&, const IterationObserver&) { return refused(p); }
}  // namespace iss
