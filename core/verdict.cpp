#include "verdict.hpp"

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <Eigen/SPQRSupport>
#include <Eigen/OrderingMethods>
#include <cmath>
#include <vector>

namespace iss {

Verdict assess_point(Problem& p, std::span<const double> x, const VerdictTolerances& tol) {
  const int n = p.num_variables(), m = p.num_constraints();
  Verdict v;
  std::vector<double> g(n), c(m), cl(m), cu(m);
  p.constraint_bounds(cl, cu);
  const double f = p.energy(x);
  p.gradient(x, g);
  p.constraints(x, c);
  v.max_violation = max_violation(c, cl, cu);
  const auto& S = p.jacobian_structure();
  std::vector<double> vals(S.size());
  p.jacobian_values(x, vals);
  v.finite = std::isfinite(f) && std::isfinite(v.max_violation);
  for (double gi : g) v.finite = v.finite && std::isfinite(gi);
  for (double a : vals) v.finite = v.finite && std::isfinite(a);
  if (!v.finite) {
    v.kkt_residual = std::numeric_limits<double>::infinity();
    return v;
  }
  const Eigen::Map<const Eigen::VectorXd> gv(g.data(), n);
  const double gnorm = gv.lpNorm<Eigen::Infinity>();
  Eigen::VectorXd r = gv;
  if (m > 0) {
    // A^T (n x m) from the equality rows; least squares min |g + A^T lambda|_2.
    std::vector<int> eq_index(m, -1);
    int me = 0;
    for (int k = 0; k < m; ++k)
      if (cl[k] == cu[k]) eq_index[k] = me++;
    if (me > 0) {
      if (static_cast<long>(n) * me <= 4'000'000L) {
        Eigen::MatrixXd At = Eigen::MatrixXd::Zero(n, me);
        for (size_t e = 0; e < S.size(); ++e)
          if (eq_index[S[e].row] >= 0) At(S[e].col, eq_index[S[e].row]) += vals[e];
        // Column-pivoted, rank-revealing: the paper's overlap pair makes A rank-deficient.
        Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(At);
        const Eigen::VectorXd lambda = cod.solve(-gv);
        r = gv + At * lambda;
      } else {
        std::vector<Eigen::Triplet<double>> trip;
        for (size_t e = 0; e < S.size(); ++e)
          if (eq_index[S[e].row] >= 0) trip.emplace_back(S[e].col, eq_index[S[e].row], vals[e]);
        Eigen::SparseMatrix<double> At(n, me);
        At.setFromTriplets(trip.begin(), trip.end());
        At.makeCompressed();
        // SuiteSparseQR: multifrontal and rank-revealing; Eigen's own SparseQR is far too slow on
        // the 80 000 x 20 000 Jacobians of long strands.
        Eigen::SPQR<Eigen::SparseMatrix<double>> qr(At);
        const Eigen::VectorXd lambda = qr.solve(Eigen::VectorXd(-gv));
        r = gv + At * lambda;
      }
    }
  }
  v.kkt_residual = r.lpNorm<Eigen::Infinity>() / std::max(1.0, gnorm);
  v.finite = std::isfinite(v.kkt_residual);
  v.feasible = v.max_violation <= tol.feasibility;
  v.stationary = v.kkt_residual <= tol.optimality;
  return v;
}

std::string stage_status(SolverExit exit, const Verdict& v) {
  if (v.converged()) return "converged";
  if (!v.finite) return "diverged";
  switch (exit) {
    case SolverExit::IterationLimit: return "max_iterations";
    case SolverExit::TimeLimit: return "time_limit";
    case SolverExit::Infeasible: return "infeasible";
    case SolverExit::Diverged: return "diverged";
    default: return "failed";
  }
}

}  // namespace iss
