#include "iss/verdict.hpp"

#include "iss/kkt_system.hpp"

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <Eigen/SPQRSupport>
#include <Eigen/OrderingMethods>
#include <cmath>
#include <cstdint>
#include <memory>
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

Verdict assess_point(Problem& p, std::span<const double> x, const VerdictTolerances& tol, Problem* measured,
                     std::span<const double> measured_x) {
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
  if (measured) v.stationarity = newton_stationarity(*measured, measured_x);
  else if (p.has_hessian()) v.stationarity = newton_stationarity(p, x);
  v.stationary = v.stationarity.computed && v.stationarity.measure <= tol.stationarity;
  if (v.stationarity.minimum) v.second_order = Verdict::SecondOrder::Minimum;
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

namespace iss {

namespace {

// Deterministic signs +-1 (a 64-bit LCG's top bit): the floor estimate must be reproducible.
double pseudo_random_sign(std::uint64_t& state) {
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return (state >> 63) ? 1.0 : -1.0;
}

}  // namespace

Stationarity newton_stationarity(Problem& problem, std::span<const double> x_in) {
  using Vec = Eigen::VectorXd;
  Stationarity out;
  if (!problem.has_hessian()) return out;
  const int n = problem.num_variables(), m = problem.num_constraints();
  {
    std::vector<double> cl(m), cu(m);
    problem.constraint_bounds(cl, cu);
    for (int k = 0; k < m; ++k)
      if (cl[k] != cu[k]) return out;
  }
  // Unit-free numbers where the problem suggests them; the measure is a ratio of energies.
  std::unique_ptr<ScaledProblem> scaled = ScaledProblem::from_suggestion(problem);
  Problem& p = scaled ? static_cast<Problem&>(*scaled) : problem;
  Vec x = Eigen::Map<const Vec>(x_in.data(), n);
  if (scaled)
    for (int i = 0; i < n; ++i) x[i] *= scaled->variable_scales()[i];
  const std::span<const double> xs(x.data(), static_cast<size_t>(n));
  const double f = p.energy(xs);
  Vec g(n);
  p.gradient(xs, {g.data(), static_cast<size_t>(n)});
  const auto& js = p.jacobian_structure();
  const auto& hs = p.hessian_structure();
  Vec a(static_cast<Eigen::Index>(js.size()));
  p.jacobian_values(xs, {a.data(), js.size()});
  if (!std::isfinite(f) || !g.allFinite() || !a.allFinite()) return out;

  KktSystem kkt(n, m, hs, js);
  if (!kkt.analysed()) return out;
  const double a_max = a.size() ? std::max(a.lpNorm<Eigen::Infinity>(), 1e-300) : 1.0;
  // Least-squares multipliers: [I A^T; A -dc] [s; l] = [-g; 0], refined against dc = 0.
  Vec lambda = Vec::Zero(m);
  int pos = 0, neg = 0;
  if (m > 0) {
    kkt.assemble(nullptr, a.data(), 0.0, 1e-8 * a_max * a_max);
    if (!kkt.factorize(pos, neg)) return out;
    Vec rhs = Vec::Zero(n + m);
    rhs.head(n) = -g;
    bool exact = false;
    lambda = kkt.solve(rhs, 1e-14, exact).tail(m);
    if (!lambda.allFinite()) return out;
  }
  Vec r = g;
  for (size_t e = 0; e < js.size(); ++e) r[js[e].col] += a[e] * lambda[js[e].row];
  Vec h(static_cast<Eigen::Index>(hs.size()));
  p.hessian_values(xs, 1.0, {lambda.data(), static_cast<size_t>(m)}, {h.data(), hs.size()});
  if (!h.allFinite()) return out;
  const double h_max = h.size() ? std::max(h.lpNorm<Eigen::Infinity>(), 1e-300) : 1.0;
  // A small regularisation of the constraint block keeps the constraint-first elimination defined;
  // refinement against dc = 0 removes it from the solves.
  kkt.assemble(h.data(), a.data(), 0.0, 1e-8 * a_max * a_max / h_max);
  if (!kkt.factorize(pos, neg)) return out;
  out.minimum = pos == n && neg == m;
  const auto tangential_decrease = [&](const Vec& v) {
    Vec rhs = Vec::Zero(n + m);
    rhs.head(n) = -v;
    bool exact = false;
    const Vec s = kkt.solve(rhs, 1e-14, exact);
    return 0.5 * std::abs(v.dot(s.head(n)));
  };
  // The price of the remaining violation at the multipliers: with many rows each within its
  // tolerance, their sum can be worth more energy than the tangential step.
  Vec c(m), cl(m), cu(m);
  p.constraints(xs, {c.data(), static_cast<size_t>(m)});
  p.constraint_bounds({cl.data(), static_cast<size_t>(m)}, {cu.data(), static_cast<size_t>(m)});
  const double violation_price = m > 0 ? std::abs(lambda.dot(c - cl)) : 0.0;
  const double decrease = tangential_decrease(r) + violation_price;
  if (!std::isfinite(decrease)) return out;
  const double f_unit = scaled ? 1.0 / scaled->objective_scale() : 1.0;
  out.computed = true;
  out.energy_decrease = decrease * f_unit;
  out.measure = decrease == 0.0 ? 0.0 : decrease / std::abs(f);
  double floor = 0;
  bool has_floor = false;
  Vec t(n);
  if (p.gradient_term_magnitudes(xs, {t.data(), static_cast<size_t>(n)})) {
    for (size_t e = 0; e < js.size(); ++e) t[js[e].col] += std::abs(a[e] * lambda[js[e].row]);
    std::uint64_t state = 0x9e3779b97f4a7c15ULL;
    Vec noise(n);
    for (int i = 0; i < n; ++i) noise[i] = std::numeric_limits<double>::epsilon() * t[i] * pseudo_random_sign(state);
    floor += tangential_decrease(noise);
    has_floor = true;
  }
  Vec rho(n);
  if (p.representation_rounding(xs, {rho.data(), static_cast<size_t>(n)})) {
    // The expected energy of independent perturbations rho_i: 1/2 sum_i H_ii rho_i^2.
    for (size_t e = 0; e < hs.size(); ++e)
      if (hs[e].row == hs[e].col) floor += 0.5 * std::abs(h[e]) * rho[hs[e].row] * rho[hs[e].row];
    has_floor = true;
  }
  if (has_floor) out.floor = floor == 0.0 ? 0.0 : floor / std::abs(f);
  return out;
}

}  // namespace iss
