#include "iss/verdict.hpp"

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <Eigen/SPQRSupport>
#include <Eigen/OrderingMethods>
#include <cmath>
#include <numeric>
#include <vector>

namespace iss {

namespace {

// Least squares on the block of A^T with the given variables (rows of At) and equality rows
// (columns): the residual g + A^T lambda of those variables is written to r.
void solve_block(const std::vector<int>& vars, const std::vector<int>& rows, const std::vector<SparsityEntry>& S,
                 std::span<const double> vals, const std::vector<std::vector<int>>& row_entries,
                 std::vector<int>& local, std::span<const double> g, long dense_limit, std::vector<double>& r) {
  const int nv = static_cast<int>(vars.size()), nr = static_cast<int>(rows.size());
  for (int i = 0; i < nv; ++i) local[vars[i]] = i;
  Eigen::VectorXd gb(nv);
  for (int i = 0; i < nv; ++i) gb[i] = g[vars[i]];
  Eigen::VectorXd rb;
  if (static_cast<long>(nv) * nr <= dense_limit) {
    Eigen::MatrixXd At = Eigen::MatrixXd::Zero(nv, nr);
    for (int k = 0; k < nr; ++k)
      for (int e : row_entries[rows[k]]) At(local[S[e].col], k) += vals[e];
    // Column-pivoted, rank-revealing: the paper's overlap pair makes A rank-deficient.
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(At);
    const Eigen::VectorXd lambda = cod.solve(-gb);
    rb = gb + At * lambda;
  } else {
    std::vector<Eigen::Triplet<double>> trip;
    for (int k = 0; k < nr; ++k)
      for (int e : row_entries[rows[k]]) trip.emplace_back(local[S[e].col], k, vals[e]);
    Eigen::SparseMatrix<double> At(nv, nr);
    At.setFromTriplets(trip.begin(), trip.end());
    At.makeCompressed();
    // SuiteSparseQR: multifrontal and rank-revealing; Eigen's own SparseQR is far too slow on
    // the 80 000 x 20 000 Jacobians of long strands.
    Eigen::SPQR<Eigen::SparseMatrix<double>> qr(At);
    const Eigen::VectorXd lambda = qr.solve(Eigen::VectorXd(-gb));
    rb = gb + At * lambda;
  }
  for (int i = 0; i < nv; ++i) r[vars[i]] = rb[i];
}

}  // namespace

// The problem splits over the connected components of the graph in which a constraint row links its
// variables (the strands of stages I and II, the overlap groups of stage III): each component is
// solved on its own, exactly the same least-squares problem, at a fraction of one factorisation of
// the whole block-diagonal A (a dense QR costs n m^2: three strands together cost 9 times their
// blocks). Variables that no row touches keep r_i = g_i.
std::vector<double> stationarity_residual(int n, const std::vector<SparsityEntry>& S, std::span<const double> vals,
                                          std::span<const double> g, const std::vector<bool>& equality_row,
                                          long dense_limit) {
  const int m = static_cast<int>(equality_row.size());
  std::vector<double> r(g.begin(), g.end());
  std::vector<std::vector<int>> row_entries(static_cast<size_t>(m));
  for (size_t e = 0; e < S.size(); ++e)
    if (equality_row[S[e].row]) row_entries[S[e].row].push_back(static_cast<int>(e));
  std::vector<int> parent(static_cast<size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (int k = 0; k < m; ++k)
    for (size_t q = 1; q < row_entries[k].size(); ++q)
      parent[find(S[row_entries[k][q]].col)] = find(S[row_entries[k][0]].col);
  // Blocks by root, in order of first appearance.
  std::vector<int> block_of(static_cast<size_t>(n), -1);
  std::vector<std::vector<int>> vars, rows;
  const auto block = [&](int col) {
    const int root = find(col);
    if (block_of[root] < 0) {
      block_of[root] = static_cast<int>(vars.size());
      vars.emplace_back();
      rows.emplace_back();
    }
    return block_of[root];
  };
  std::vector<bool> in_row(static_cast<size_t>(n), false);
  for (int k = 0; k < m; ++k) {
    if (row_entries[k].empty()) continue;  // a row without entries: its multiplier changes nothing
    rows[block(S[row_entries[k][0]].col)].push_back(k);
    for (int e : row_entries[k]) in_row[S[e].col] = true;
  }
  for (int j = 0; j < n; ++j)
    if (in_row[j]) vars[block(j)].push_back(j);
  std::vector<int> local(static_cast<size_t>(n), -1);
  for (size_t b = 0; b < vars.size(); ++b) solve_block(vars[b], rows[b], S, vals, row_entries, local, g, dense_limit, r);
  return r;
}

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
  const double gnorm = Eigen::Map<const Eigen::VectorXd>(g.data(), n).lpNorm<Eigen::Infinity>();
  std::vector<bool> equality(static_cast<size_t>(m));
  for (int k = 0; k < m; ++k) equality[k] = cl[k] == cu[k];
  const std::vector<double> rv = stationarity_residual(n, S, vals, g, equality);
  const Eigen::Map<const Eigen::VectorXd> r(rv.data(), n);
  v.kkt_residual = r.lpNorm<Eigen::Infinity>() / std::max(1.0, gnorm);
  v.finite = std::isfinite(v.kkt_residual);
  v.feasible = v.max_violation <= tol.feasibility;
  v.stationary = v.kkt_residual <= tol.optimality;
  return v;
}

StageStatus stage_status(SolverExit exit, const Verdict& v) {
  if (v.converged()) return StageStatus::Converged;
  if (!v.finite) return StageStatus::Diverged;
  switch (exit) {
    case SolverExit::IterationLimit: return StageStatus::MaxIterations;
    case SolverExit::TimeLimit: return StageStatus::TimeLimit;
    case SolverExit::Infeasible: return StageStatus::Infeasible;
    case SolverExit::Diverged: return StageStatus::Diverged;
    default: return StageStatus::Failed;
  }
}

}  // namespace iss
