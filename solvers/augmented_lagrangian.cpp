// Our own augmented-Lagrangian method for equality-constrained problems,
//   minimise f(x)  subject to  c(x) = cl  (every row with cl == cu, no finite variable bounds),
// with the augmented Lagrangian  L_A(x; lambda, rho) = f + lambda . c~ + rho/2 |c~|^2,  c~ = c - cl.
//
// The outer loop (run_outer below) is shared; an InnerSolver minimises L_A for fixed (lambda, rho):
//   - CeresInner: Levenberg-Marquardt on the least-squares form. Energy residuals r(x) from the
//     Problem, constraint residuals sqrt(rho) (c~_k + lambda_k / rho); half their squared norm is
//     L_A + |lambda|^2 / (2 rho), so both have the same minimisers and the same gradient.
//     Sparsity: one scalar parameter block per variable that occurs in some row, one residual block
//     per residual row over exactly the variables of that row (read from the triplet structures,
//     duplicates summed). Ceres therefore sees the true sparsity of J^T J and SPARSE_NORMAL_CHOLESKY
//     (SuiteSparse/CHOLMOD) factorises it. All rows are evaluated together, once per point, by a
//     ceres::EvaluationCallback; the row cost functions only read that cache.
//   - GslInner: GSL multimin vector_bfgs2 on L_A with gradient  grad f + J^T (lambda + rho c~).
//
// Units: when the problem suggests scale factors (Problem::scaling) and AugmentedLagrangianOptions::
// scaled is on (the default), the whole driver runs on the ScaledProblem, whose numbers are free of
// the scene's units: rho, omega, the max(1, .) floors and the curvature probe's step h are then the
// same numbers in metres and in millimetres, and so are the iterates (tests/test_augmented_lagrangian.cpp).
// The stopping tests (3 below) stay in the caller's units: violations row by row and the Lagrangian
// gradient mapped back (v_i = v~_i sx_i / so), the numbers the workbench's verdict uses.
//
// Outer loop, iteration k = 1, 2, ... (options.max_iterations counts these):
//   1. inner solve to |grad L_A|_inf <= omega_k * max(1, |grad f(x_k)|_inf), at most
//      kInnerIterationsPerOuter * options.max_iterations inner iterations (option
//      "inner_max_iterations" overrides), within the remaining wall time;
//   2. lambda+ = lambda + rho c~(x)  (penalty mode: lambda stays 0, its multiplier estimate is rho c~);
//   3. Success when max|c~| <= options.constraint_tolerance and
//      |grad f + J^T lambda+|_inf / max(1, |grad f|_inf) <= options.tolerance (caller's units);
//   4. AL: lambda <- lambda+, and rho <- min(g rho, rho_max) when max|c~| is above both
//      options.constraint_tolerance and 0.25 * (previous max|c~|);
//      penalty: rho <- min(g rho, rho_max) while max|c~| > options.constraint_tolerance
//      (g: option "rho_growth", 10);
//   5. omega_{k+1} = max(0.1 * options.tolerance, 0.1 * omega_k), omega_1 = max(1e-2, options.tolerance);
//   6. Failure ("stalled") when the inner solver has not moved x in 3 consecutive outer iterations:
//      both inner solvers accept steps by comparing values of L_A, so once the decrease still
//      available is below the rounding of L_A (gradient ~ sqrt(eps |L_A| |Hessian|)) nothing more can
//      happen; without this rule the loop would spin to max_iterations on rounding noise.
// IterationLimit after options.max_iterations outer iterations; TimeLimit at options.time_limit_s
// (checked between outer iterations and inside both inner solvers); Diverged on a non-finite iterate,
// energy, gradient, constraint, Jacobian or multiplier; Failure when the inner solver fails.
//
// Initial penalty rho_0 (option "rho0" overrides): the larger of two balances at the start point,
// each with the units of f / c^2 (so a pure number in the scaled problem):
//   gradient balance:  rho J^T c~ is ten times the energy gradient in the inf-norm,
//                      rho = 10 |grad f(x0)|_inf / |J(x0)^T c~(x0)|_inf  (only when the start is
//                      infeasible beyond options.constraint_tolerance; otherwise J^T c~ is noise);
//   curvature balance: rho |grad c_k|^2 (largest row) is ten times the largest curvature of f,
//                      estimated by 8 power iterations on gradient differences
//                      (grad f(x0 + h d) - grad f(x0)) / h, h = 1e-6 max(1, |x0|_inf), from the
//                      steepest descent (the all-ones direction if grad f = 0): the penalty then
//                      dominates the energy's stiffest curvature across the constraints from the
//                      start (with one direction only, rod stage II got rho0 ~ 2e2 from the soft
//                      twist, and Levenberg-Marquardt collapsed an edge to release bending energy);
// and when neither applies (no constraint gradient), a balance of values,
//   rho = 10 max(1, |f(x0)|) / max(1, |c~(x0)|^2 / 2).
// rho_0 is clamped to [1e-8, 1e8] and to rho_max.
//
// Penalty cap rho_max (option "rho_max" overrides), derived from rounding: every inner gradient and
// the multiplier update carry the term rho c~(x), and c~ is computed with an absolute rounding error
// of about eps (times the size of its terms, about 1 in the scaled numbers). J^T (rho c~) therefore
// carries an error up to rho eps |J|_1 (|J|_1 the largest absolute column sum of the Jacobian), which
// neither the inner solver nor the multiplier update can remove. For the stationarity test of step
// 3 to stay reachable that error must stay below the tolerance it tests, with room to spare:
//   rho eps |J(x0)|_1 <= kRoundingShare * options.tolerance * max(1, |grad f(x0)|_inf),
//   rho_max = kRoundingShare * options.tolerance * max(1, |grad f(x0)|_inf) / (eps |J(x0)|_1),
// with kRoundingShare = 0.1. Above it the iteration can only stall (the driver then used to climb
// to 1e12 and end stage III at 2 779 J instead of 110.57 J: docs/peers.md). Beyond rho_max the
// method relies on the multiplier updates alone, which is what an augmented Lagrangian is for.
#include "iss/solvers/augmented_lagrangian.hpp"

#include "iss/solvers/config.hpp"

#if ISS_WITH_CERES
#include <ceres/ceres.h>
#endif
#if ISS_WITH_GSL
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multimin.h>
#include <gsl/gsl_vector.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "iss/solvers/option_reader.hpp"

namespace iss {
namespace {

constexpr int kInnerIterationsPerOuter = 10;  // inner budget per inner solve = this x max_iterations
constexpr int kMinInnerIterations = 10;
constexpr double kSufficientDecrease = 0.25;
constexpr double kDefaultRhoMax = 1e12;  // the penalty mode's cap, and when the Jacobian is zero
constexpr double kRoundingShare = 0.1;  // share of the stationarity tolerance left to rounding (above)
constexpr double kOmegaFirst = 1e-2;
constexpr double kOmegaFactor = 0.1;
constexpr int kCurvatureProbes = 8;   // gradient differences for the curvature of f at the start
constexpr int kMaxUnmovedOuter = 3;  // outer iterations in a row without an inner step: stalled

double inf_norm(std::span<const double> v) {
  double m = 0;
  for (double a : v) m = std::max(m, std::abs(a));
  return m;
}

bool all_finite(std::span<const double> v) {
  return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// ---- Everything the outer loop needs at one point -------------------------------------------------

struct PointValues {
  double f = 0;
  std::vector<double> g, c, jac;  // c is shifted: c(x) - cl
  bool finite = true;
};

void evaluate_point(Problem& p, std::span<const double> cl, std::span<const double> x, PointValues& out) {
  out.g.resize(x.size());
  out.c.resize(cl.size());
  out.jac.resize(p.jacobian_structure().size());
  out.f = p.energy(x);
  p.gradient(x, out.g);
  p.constraints(x, out.c);
  for (size_t k = 0; k < cl.size(); ++k) out.c[k] -= cl[k];
  p.jacobian_values(x, out.jac);
  out.finite = std::isfinite(out.f) && all_finite(out.g) && all_finite(out.c) && all_finite(out.jac);
}

// out = J^T y
void jacobian_transpose_times(const std::vector<SparsityEntry>& s, std::span<const double> vals,
                              std::span<const double> y, std::span<double> out) {
  std::fill(out.begin(), out.end(), 0.0);
  for (size_t e = 0; e < s.size(); ++e) out[s[e].col] += vals[e] * y[s[e].row];
}

// ---- The inner solvers -----------------------------------------------------------------------------

struct InnerResult {
  enum class Status { Converged, IterationLimit, Stalled, TimeLimit, NonFinite, Failure };
  Status status = Status::Failure;
  int iterations = 0;
  std::string message;
};

class InnerSolver {
 public:
  virtual ~InnerSolver() = default;
  virtual const char* name() const = 0;
  // Minimises L_A(.; lambda, rho) from x, which receives the result (an iterate at which L_A and its
  // gradient are finite, or the start point if the solver could not move), until
  // |grad L_A|_inf <= gradient_tolerance, within max_iterations and seconds_left.
  virtual InnerResult minimise(std::vector<double>& x, std::span<const double> lambda, double rho,
                               double gradient_tolerance, int max_iterations, double seconds_left) = 0;
};

#if ISS_WITH_CERES
// -- Ceres --

// Evaluates every residual row and its Jacobian once per point, for all row cost functions.
class CeresRowCache final : public ceres::EvaluationCallback {
 public:
  struct Row {
    std::vector<int> cols;  // distinct variables of the row
    int first_slot = 0;     // its Jacobian entries are slots first_slot .. first_slot + cols.size() - 1
  };

  CeresRowCache(Problem& p, std::span<const double> cl)
      : p_(p), cl_(cl.begin(), cl.end()), n_(p.num_variables()), me_(p.num_energy_residuals()),
        mc_(p.num_constraints()) {
    x.assign(n_, 0.0);
    evaluated_at_.assign(n_, 0.0);
    r_.assign(me_, 0.0);
    c_.assign(mc_, 0.0);
    jr_.assign(p.energy_residual_jacobian_structure().size(), 0.0);
    jc_.assign(p.jacobian_structure().size(), 0.0);
    rows.resize(me_ + mc_);
    // Distinct columns per row, in order of first appearance; every triplet gets its slot.
    auto build = [&](const std::vector<SparsityEntry>& s, int row_offset, int nrows, std::vector<int>& slot_of) {
      std::vector<std::vector<std::pair<int, int>>> per_row(nrows);  // (col, entry)
      for (size_t e = 0; e < s.size(); ++e) per_row[s[e].row].push_back({s[e].col, static_cast<int>(e)});
      slot_of.assign(s.size(), -1);
      for (int i = 0; i < nrows; ++i) {
        Row& row = rows[row_offset + i];
        for (auto [col, e] : per_row[i]) {
          auto it = std::find(row.cols.begin(), row.cols.end(), col);
          slot_of[e] = static_cast<int>(it - row.cols.begin());
          if (it == row.cols.end()) row.cols.push_back(col);
        }
      }
    };
    build(p.energy_residual_jacobian_structure(), 0, me_, slot_r_);
    build(p.jacobian_structure(), me_, mc_, slot_c_);
    int slot = 0;
    for (Row& row : rows) {
      row.first_slot = slot;
      slot += static_cast<int>(row.cols.size());
    }
    for (size_t e = 0; e < slot_r_.size(); ++e) slot_r_[e] += rows[p.energy_residual_jacobian_structure()[e].row].first_slot;
    for (size_t e = 0; e < slot_c_.size(); ++e) slot_c_[e] += rows[me_ + p.jacobian_structure()[e].row].first_slot;
    slots_.assign(slot, 0.0);
  }

  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    // Re-evaluate on Ceres' word or when x differs from the cached point, whichever says so.
    if (new_evaluation_point || !have_values_ || x != evaluated_at_) {
      have_values_ = have_jacobian_ = false;
      evaluated_at_ = x;
      try {
        p_.energy_residuals(x, r_);
        p_.constraints(x, c_);
        for (int k = 0; k < mc_; ++k) c_[k] -= cl_[k];
        values_finite_ = all_finite(r_) && all_finite(c_);
      } catch (const std::exception& e) {
        values_finite_ = false;
        error = e.what();
      }
      have_values_ = true;
    }
    if (evaluate_jacobians && !have_jacobian_) {
      try {
        p_.energy_residual_jacobian_values(x, jr_);
        p_.jacobian_values(x, jc_);
        std::fill(slots_.begin(), slots_.end(), 0.0);
        for (size_t e = 0; e < jr_.size(); ++e) slots_[slot_r_[e]] += jr_[e];
        for (size_t e = 0; e < jc_.size(); ++e) slots_[slot_c_[e]] += jc_[e];
        jacobian_finite_ = all_finite(slots_);
      } catch (const std::exception& e) {
        jacobian_finite_ = false;
        error = e.what();
      }
      have_jacobian_ = true;
    }
  }

  // Residual of row i (energy rows first, then constraint rows) and the factor on its Jacobian.
  bool residual(int i, double& value, double& jacobian_scale) const {
    if (!have_values_ || !values_finite_) return false;
    if (i < me_) {
      value = r_[i];
      jacobian_scale = 1.0;
    } else {
      const int k = i - me_;
      value = sqrt_rho * (c_[k] + (lambda.empty() ? 0.0 : lambda[k]) / rho);
      jacobian_scale = sqrt_rho;
    }
    return std::isfinite(value);
  }
  bool jacobian_ready() const { return have_jacobian_ && jacobian_finite_; }
  double slot(int s) const { return slots_[s]; }
  double evaluated_at(int col) const { return evaluated_at_[col]; }
  int num_energy_rows() const { return me_; }

  std::vector<double> x;  // the user memory of the scalar parameter blocks
  std::vector<Row> rows;
  double rho = 1, sqrt_rho = 1;
  std::vector<double> lambda;  // empty in penalty mode
  mutable bool contract_broken = false;  // a cost function saw a point the callback had not announced
  std::string error;

 private:
  Problem& p_;
  std::vector<double> cl_;
  int n_, me_, mc_;
  std::vector<double> evaluated_at_, r_, c_, jr_, jc_, slots_;
  std::vector<int> slot_r_, slot_c_;
  bool have_values_ = false, have_jacobian_ = false, values_finite_ = true, jacobian_finite_ = true;
};

class RowCost final : public ceres::CostFunction {
 public:
  RowCost(const CeresRowCache& cache, int row) : cache_(cache), row_(row) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->assign(cache.rows[row].cols.size(), 1);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const auto& row = cache_.rows[row_];
    for (size_t j = 0; j < row.cols.size(); ++j)
      if (parameters[j][0] != cache_.evaluated_at(row.cols[j])) {
        cache_.contract_broken = true;
        return false;
      }
    double scale = 1;
    if (!cache_.residual(row_, residuals[0], scale)) return false;
    if (jacobians != nullptr) {
      if (!cache_.jacobian_ready()) return false;
      for (size_t j = 0; j < row.cols.size(); ++j)
        if (jacobians[j] != nullptr) jacobians[j][0] = scale * cache_.slot(row.first_slot + static_cast<int>(j));
    }
    return true;
  }

 private:
  const CeresRowCache& cache_;
  int row_;
};

class CeresInner final : public InnerSolver {
 public:
  CeresInner(Problem& p, std::span<const double> cl, const AugmentedLagrangianOptions& o, bool verbose)
      : cache_(p, cl), linear_solver_(o.linear_solver), trust_region_(o.trust_region), verbose_(verbose) {
    ceres::Problem::Options po;
    po.evaluation_callback = &cache_;
    problem_ = std::make_unique<ceres::Problem>(po);
    std::vector<char> used(p.num_variables(), 0);
    for (const auto& row : cache_.rows)
      for (int col : row.cols) used[col] = 1;
    for (int i = 0; i < p.num_variables(); ++i)
      if (used[i]) problem_->AddParameterBlock(&cache_.x[i], 1);
    for (int i = 0; i < static_cast<int>(cache_.rows.size()); ++i) {
      const auto& row = cache_.rows[i];
      if (row.cols.empty()) continue;  // a constant row does not move the minimiser
      std::vector<double*> blocks;
      for (int col : row.cols) blocks.push_back(&cache_.x[col]);
      problem_->AddResidualBlock(new RowCost(cache_, i), nullptr, blocks);
      ++num_blocks_;
    }
  }
  const char* name() const override { return "Ceres LM"; }

  void set_penalty_only() { penalty_only_ = true; }

  InnerResult minimise(std::vector<double>& x, std::span<const double> lambda, double rho, double gtol,
                       int max_iterations, double seconds_left) override {
    InnerResult res;
    if (num_blocks_ == 0) {
      res.status = InnerResult::Status::Converged;
      res.message = "nothing to minimise";
      return res;
    }
    std::copy(x.begin(), x.end(), cache_.x.begin());  // in place: the parameter blocks point into it
    cache_.rho = rho;
    cache_.sqrt_rho = std::sqrt(rho);
    if (penalty_only_) cache_.lambda.clear();
    else cache_.lambda.assign(lambda.begin(), lambda.end());
    // The cache holds r, c and their Jacobians, which do not depend on rho or lambda: it stays valid.

    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type =
        trust_region_ == CeresTrustRegion::Dogleg ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
    so.linear_solver_type = linear_solver_ == CeresLinearSolver::DenseQr               ? ceres::DENSE_QR
                            : linear_solver_ == CeresLinearSolver::DenseNormalCholesky ? ceres::DENSE_NORMAL_CHOLESKY
                                                                                        : ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    so.max_num_iterations = max_iterations;
    so.max_solver_time_in_seconds = std::max(0.0, seconds_left);
    // The gradient of the Ceres cost is grad L_A exactly: that is the test that matters. The
    // function test compares relative cost decreases, which reach rounding level long before the
    // gradient does (cost ~ error^2), so it is set below rounding and only ends a stalled solve.
    // The parameter test ends a solve whose steps are at the rounding level of x.
    so.gradient_tolerance = gtol;
    so.function_tolerance = 1e-20;
    so.parameter_tolerance = 1e-15;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    std::string err;
    if (!so.IsValid(&err)) {
      res.status = InnerResult::Status::Failure;
      res.message = "invalid Ceres options: " + err;
      return res;
    }
    ceres::Solver::Summary summary;
    cache_.contract_broken = false;
    cache_.error.clear();
    ceres::Solve(so, problem_.get(), &summary);
    res.iterations = std::max(0, summary.num_successful_steps) + std::max(0, summary.num_unsuccessful_steps);
    res.message = summary.message;
    if (cache_.contract_broken) {
      res.status = InnerResult::Status::Failure;
      res.message = "Ceres evaluated a point the evaluation callback had not announced";
      return res;
    }
    if (!cache_.error.empty()) res.message += " (evaluation threw: " + cache_.error + ")";
    switch (summary.termination_type) {
      case ceres::CONVERGENCE:
      case ceres::USER_SUCCESS:
        res.status = InnerResult::Status::Converged;
        break;
      case ceres::NO_CONVERGENCE:
        res.status = summary.message.find("time") != std::string::npos ? InnerResult::Status::TimeLimit
                                                                        : InnerResult::Status::IterationLimit;
        break;
      default:
        // No usable solution (Ceres leaves the last evaluated point in the user memory): keep x.
        res.status = summary.initial_cost == -1 || !std::isfinite(summary.initial_cost)
                         ? InnerResult::Status::NonFinite
                         : InnerResult::Status::Failure;
        return res;
    }
    x = cache_.x;
    return res;
  }

 private:
  CeresRowCache cache_;
  std::unique_ptr<ceres::Problem> problem_;
  int num_blocks_ = 0;
  CeresLinearSolver linear_solver_;
  CeresTrustRegion trust_region_;
  bool verbose_ = false;
  bool penalty_only_ = false;
};

#endif  // ISS_WITH_CERES

#if ISS_WITH_GSL
// -- GSL --

class GslErrorHandlerOff {
 public:
  GslErrorHandlerOff() : old_(gsl_set_error_handler_off()) {}
  ~GslErrorHandlerOff() { gsl_set_error_handler(old_); }
  GslErrorHandlerOff(const GslErrorHandlerOff&) = delete;
  GslErrorHandlerOff& operator=(const GslErrorHandlerOff&) = delete;

 private:
  gsl_error_handler_t* old_;
};

class GslInner final : public InnerSolver {
 public:
  GslInner(Problem& p, std::span<const double> cl)
      : p_(p), cl_(cl.begin(), cl.end()), n_(p.num_variables()), m_(p.num_constraints()),
        s_(gsl_multimin_fdfminimizer_alloc(gsl_multimin_fdfminimizer_vector_bfgs2, std::max(1, n_))),
        gx_(gsl_vector_alloc(std::max(1, n_))) {
    xv_.assign(n_, 0.0);
    at_values_.assign(n_, 0.0);
    at_grad_.assign(n_, 0.0);
    g_.assign(n_, 0.0);
    c_.assign(m_, 0.0);
    jv_.assign(p.jacobian_structure().size(), 0.0);
    y_.assign(m_, 0.0);
    jty_.assign(n_, 0.0);
    fdf_.n = n_;
    fdf_.f = &GslInner::f_cb;
    fdf_.df = &GslInner::df_cb;
    fdf_.fdf = &GslInner::fdf_cb;
    fdf_.params = this;
  }
  ~GslInner() override {
    gsl_multimin_fdfminimizer_free(s_);
    gsl_vector_free(gx_);
  }
  GslInner(const GslInner&) = delete;
  GslInner& operator=(const GslInner&) = delete;
  const char* name() const override { return "GSL vector_bfgs2"; }

  InnerResult minimise(std::vector<double>& x, std::span<const double> lambda, double rho, double gtol,
                       int max_iterations, double seconds_left) override {
    InnerResult res;
    Stopwatch clock;
    lambda_.assign(lambda.begin(), lambda.end());
    rho_ = rho;
    have_values_ = have_grad_ = false;
    error_.clear();
    if (n_ == 0) {
      res.status = InnerResult::Status::Converged;
      return res;
    }
    for (int i = 0; i < n_; ++i) gsl_vector_set(gx_, i, x[i]);
    // First trial step: 1% of the largest coordinate (at least 1e-2); bfgs2 scales later steps itself.
    const double step = 1e-2 * std::max(1.0, inf_norm(x));
    const double line_search_tol = 0.1;
    int st = gsl_multimin_fdfminimizer_set(s_, &fdf_, gx_, step, line_search_tol);
    if (st != GSL_SUCCESS || !std::isfinite(gsl_multimin_fdfminimizer_minimum(s_))) {
      res.status = nonfinite_ ? InnerResult::Status::NonFinite : InnerResult::Status::Failure;
      res.message = std::string("gsl_multimin_fdfminimizer_set: ") + gsl_strerror(st) + error_;
      return res;
    }
    bool restarted = false;
    for (;;) {
      const gsl_vector* gr = gsl_multimin_fdfminimizer_gradient(s_);
      double gn = 0;
      for (int i = 0; i < n_; ++i) gn = std::max(gn, std::abs(gsl_vector_get(gr, i)));
      if (gn <= gtol) {
        res.status = InnerResult::Status::Converged;
        res.message = "gradient norm " + fmt(gn) + " <= " + fmt(gtol);
        break;
      }
      if (res.iterations >= max_iterations) {
        res.status = InnerResult::Status::IterationLimit;
        res.message = "inner iteration limit, gradient norm " + fmt(gn);
        break;
      }
      if (clock.seconds() >= seconds_left) {
        res.status = InnerResult::Status::TimeLimit;
        res.message = "time limit inside bfgs2";
        break;
      }
      nonfinite_ = false;
      st = gsl_multimin_fdfminimizer_iterate(s_);
      ++res.iterations;
      if (st == GSL_SUCCESS) {
        restarted = false;
        continue;
      }
      // No progress (usually the line search at rounding level): restart once along the steepest
      // descent; a second failure in a row ends this inner solve.
      if (restarted) {
        res.status = InnerResult::Status::Stalled;
        res.message = std::string("bfgs2 stopped: ") + gsl_strerror(st) + ", gradient norm " + fmt(gn) + error_;
        break;
      }
      gsl_multimin_fdfminimizer_restart(s_);
      restarted = true;
    }
    const gsl_vector* xs = gsl_multimin_fdfminimizer_x(s_);
    std::vector<double> out(n_);
    for (int i = 0; i < n_; ++i) out[i] = gsl_vector_get(xs, i);
    if (!all_finite(out) || !std::isfinite(gsl_multimin_fdfminimizer_minimum(s_))) {
      res.status = InnerResult::Status::NonFinite;
      res.message += " (non-finite iterate)";
      return res;
    }
    x = std::move(out);
    return res;
  }

 private:
  void load(const gsl_vector* v) {
    for (int i = 0; i < n_; ++i) xv_[i] = gsl_vector_get(v, i);
  }
  bool ensure_values() {
    if (have_values_ && at_values_ == xv_) return values_ok_;
    at_values_ = xv_;
    have_values_ = true;
    try {
      f_ = p_.energy(xv_);
      p_.constraints(xv_, c_);
      for (int k = 0; k < m_; ++k) c_[k] -= cl_[k];
      values_ok_ = std::isfinite(f_) && all_finite(c_);
    } catch (const std::exception& e) {
      error_ = std::string(" (evaluation threw: ") + e.what() + ")";
      values_ok_ = false;
    }
    return values_ok_;
  }
  bool ensure_gradient() {
    if (!ensure_values()) return false;
    if (have_grad_ && at_grad_ == xv_) return grad_ok_;
    at_grad_ = xv_;
    have_grad_ = true;
    try {
      p_.gradient(xv_, g_);
      p_.jacobian_values(xv_, jv_);
      grad_ok_ = all_finite(g_) && all_finite(jv_);
    } catch (const std::exception& e) {
      error_ = std::string(" (evaluation threw: ") + e.what() + ")";
      grad_ok_ = false;
    }
    return grad_ok_;
  }
  double value() {
    if (!ensure_values()) {
      nonfinite_ = true;
      return std::numeric_limits<double>::quiet_NaN();
    }
    double v = f_;
    for (int k = 0; k < m_; ++k) v += (lambda_[k] + 0.5 * rho_ * c_[k]) * c_[k];
    return v;
  }
  void gradient(gsl_vector* out) {
    if (!ensure_gradient()) {
      nonfinite_ = true;
      for (int i = 0; i < n_; ++i) gsl_vector_set(out, i, std::numeric_limits<double>::quiet_NaN());
      return;
    }
    for (int k = 0; k < m_; ++k) y_[k] = lambda_[k] + rho_ * c_[k];
    jacobian_transpose_times(p_.jacobian_structure(), jv_, y_, jty_);
    for (int i = 0; i < n_; ++i) gsl_vector_set(out, i, g_[i] + jty_[i]);
  }
  static double f_cb(const gsl_vector* v, void* self) {
    auto* s = static_cast<GslInner*>(self);
    s->load(v);
    return s->value();
  }
  static void df_cb(const gsl_vector* v, void* self, gsl_vector* g) {
    auto* s = static_cast<GslInner*>(self);
    s->load(v);
    s->gradient(g);
  }
  static void fdf_cb(const gsl_vector* v, void* self, double* f, gsl_vector* g) {
    auto* s = static_cast<GslInner*>(self);
    s->load(v);
    *f = s->value();
    s->gradient(g);
  }

  Problem& p_;
  std::vector<double> cl_;
  int n_, m_;
  gsl_multimin_fdfminimizer* s_;
  gsl_vector* gx_;
  gsl_multimin_function_fdf fdf_{};
  std::vector<double> xv_, at_values_, at_grad_, g_, c_, jv_, y_, jty_, lambda_;
  double f_ = 0, rho_ = 1;
  bool have_values_ = false, have_grad_ = false, values_ok_ = false, grad_ok_ = false, nonfinite_ = false;
  std::string error_;
};

#endif  // ISS_WITH_GSL

// ---- The outer loop --------------------------------------------------------------------------------

SolverReport start_report(Problem& p) {
  SolverReport r;
  r.x.assign(p.num_variables(), 0.0);
  p.start_point(r.x);
  return r;
}

// Refusal reasons, or nothing when the problem is one we handle; fills cl with the equality levels.
std::optional<std::string> check_equality_problem(Problem& p, std::vector<double>& cl) {
  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> lo(n), hi(n), cu(m);
  cl.assign(m, 0.0);
  p.variable_bounds(lo, hi);
  p.constraint_bounds(cl, cu);
  int bounded = 0, inequalities = 0;
  for (int i = 0; i < n; ++i)
    if (std::isfinite(lo[i]) || std::isfinite(hi[i])) ++bounded;
  for (int k = 0; k < m; ++k)
    if (!(cl[k] == cu[k]) || !std::isfinite(cl[k])) ++inequalities;
  if (bounded == 0 && inequalities == 0) return std::nullopt;
  std::string msg = "equality-constrained problems only:";
  if (inequalities > 0) msg += " " + std::to_string(inequalities) + " constraint rows with cl != cu";
  if (bounded > 0)
    msg += std::string(inequalities > 0 ? ";" : "") + " " + std::to_string(bounded) + " variables with finite bounds";
  return msg;
}

enum class Mode { AugmentedLagrangian, Penalty };

// The caller's units seen from the solved numbers: f = f~ / so, x_i = x~_i / sx_i, c_k = c~_k / sc_k.
// Gradients and Lagrangian gradients map back as v_i = v~_i sx_i / so; identity when not scaled.
struct CallerUnits {
  double so = 1.0;
  std::vector<double> sx, sc;
  double violation(std::span<const double> c) const {  // c shifted (c - cl)
    double v = 0;
    for (size_t k = 0; k < c.size(); ++k) v = std::max(v, std::abs(c[k]) / (sc.empty() ? 1.0 : sc[k]));
    return v;
  }
  double gradient_norm(std::span<const double> g) const {
    double v = 0;
    for (size_t i = 0; i < g.size(); ++i) v = std::max(v, std::abs(g[i]) * (sx.empty() ? 1.0 : sx[i]) / so);
    return v;
  }
};

// The derived cap on rho (see the top of the file): the rounding of rho c~ must stay below the
// stationarity tolerance, rho eps |J|_1 <= kRoundingShare tol max(1, |g|).
double rounding_cap(const SolverOptions& o, const PointValues& pv, const std::vector<SparsityEntry>& js, int n) {
  std::vector<double> colsum(n, 0.0);
  for (size_t e = 0; e < js.size(); ++e) colsum[js[e].col] += std::abs(pv.jac[e]);
  const double jmax = n > 0 ? *std::max_element(colsum.begin(), colsum.end()) : 0.0;
  if (!(jmax > 0)) return kDefaultRhoMax;
  const double eps = std::numeric_limits<double>::epsilon();
  return kRoundingShare * o.tolerance * std::max(1.0, inf_norm(pv.g)) / (eps * jmax);
}

SolverReport run_outer(Problem& p, const SolverOptions& options, const AugmentedLagrangianOptions& alo,
                       const CallerUnits& units, const IterationObserver& observer, const std::vector<double>& cl,
                       InnerSolver& inner, Mode mode) {
  Stopwatch clock;
  SolverReport report = start_report(p);
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& js = p.jacobian_structure();
  std::vector<double>& x = report.x;

  const long inner_budget_l =
      alo.inner_max_iterations > 0
          ? alo.inner_max_iterations
          : std::max<long>(kMinInnerIterations,
                           static_cast<long>(kInnerIterationsPerOuter) * std::max(0, options.max_iterations));
  const int inner_budget = static_cast<int>(std::min<long>(inner_budget_l, std::numeric_limits<int>::max()));

  PointValues pv;
  std::vector<double> jty(n), y(m);
  evaluate_point(p, cl, x, pv);
  if (!pv.finite) {
    report.exit = SolverExit::Diverged;
    report.message = "non-finite energy, gradient, constraints or Jacobian at the start point";
    report.wall_time_s = clock.seconds();
    return report;
  }

  // Penalty cap (see the top of the file).
  std::string cap_rule = "given";
  double rho_max = alo.rho_max;
  if (rho_max <= 0 && mode == Mode::Penalty) {
    // A pure penalty reaches feasibility only as rho grows without bound (violation ~ |lambda| / rho),
    // so it gets no rounding cap: it cannot meet both tests at once (docs/peers.md).
    rho_max = kDefaultRhoMax;
    cap_rule = "penalty: uncapped";
  } else if (rho_max <= 0) {
    rho_max = rounding_cap(options, pv, js, n);
    cap_rule = "rounding rule";
  }

  // Initial penalty (see the top of the file).
  double rho = alo.rho0;
  std::string rho_rule = "given";
  if (rho <= 0) {
    rho = 0;
    // Gradient balance, when the start is infeasible beyond tolerance (a feasible start's J^T c is
    // rounding noise and says nothing about the scale of c).
    jacobian_transpose_times(js, pv.jac, pv.c, jty);
    const double gn = inf_norm(pv.g), jtc = inf_norm(jty);
    if (gn > 0 && jtc > 0 && units.violation(pv.c) > options.constraint_tolerance) {
      rho = 10.0 * gn / jtc;
      rho_rule = "gradient balance";
    }
    // Curvature balance: rho |grad c_k|^2 ten times the curvature of f along the steepest descent
    // (or, for a stationary start, the all-ones direction), from one gradient difference.
    std::vector<double> rownorm2(m, 0.0);
    for (size_t e = 0; e < js.size(); ++e) rownorm2[js[e].row] += pv.jac[e] * pv.jac[e];
    const double jmax2 = m > 0 ? *std::max_element(rownorm2.begin(), rownorm2.end()) : 0.0;
    if (n > 0 && jmax2 > 0) {
      // Largest curvature of f by a few power iterations on gradient differences, from the steepest
      // descent (or, for a stationary start, the all-ones direction).
      std::vector<double> d(n, 1.0), xh(n), gh(n);
      auto normalise = [](std::vector<double>& v) {
        double s2 = 0;
        for (double vi : v) s2 += vi * vi;
        if (!(s2 > 0) || !std::isfinite(s2)) return false;
        for (double& vi : v) vi /= std::sqrt(s2);
        return true;
      };
      for (int i = 0; i < n; ++i) d[i] = -pv.g[i];
      if (!normalise(d)) {
        std::fill(d.begin(), d.end(), 1.0);
        normalise(d);
      }
      const double h = 1e-6 * std::max(1.0, inf_norm(x));
      double kappa = 0;
      for (int it = 0; it < kCurvatureProbes; ++it) {
        for (int i = 0; i < n; ++i) xh[i] = x[i] + h * d[i];
        p.gradient(xh, gh);
        double k2 = 0;
        for (int i = 0; i < n; ++i) {
          d[i] = (gh[i] - pv.g[i]) / h;
          k2 += d[i] * d[i];
        }
        if (!std::isfinite(k2)) break;
        kappa = std::max(kappa, std::sqrt(k2));
        if (!normalise(d)) break;
      }
      if (std::isfinite(kappa) && 10.0 * kappa / jmax2 > rho) {
        rho = 10.0 * kappa / jmax2;
        rho_rule = "curvature balance";
      }
    }
    if (!(rho > 0) || !std::isfinite(rho)) {  // nothing to balance against: balance values
      double c2 = 0;
      for (double ck : pv.c) c2 += ck * ck;
      rho = 10.0 * std::max(1.0, std::abs(pv.f)) / std::max(1.0, 0.5 * c2);
      rho_rule = "value balance";
    }
    rho = std::clamp(rho, 1e-8, 1e8);
  }
  if (rho > rho_max) {
    rho = rho_max;
    rho_rule += ", capped";
  }
  const double rho0 = rho;

  std::vector<double> lambda(m, 0.0), lambda_plus(m, 0.0);
  double omega = std::max(kOmegaFirst, options.tolerance);
  const double omega_min = kOmegaFactor * options.tolerance;
  double prev_violation = units.violation(pv.c);
  long inner_total = 0;
  std::string last_inner;
  std::string reason;
  SolverExit exit = SolverExit::IterationLimit;
  double violation = prev_violation, kkt = std::numeric_limits<double>::infinity();
  std::vector<double> prev_x;
  int outer = 0, unmoved = 0;

  for (;;) {
    if (outer >= options.max_iterations) {
      exit = SolverExit::IterationLimit;
      reason = "outer iteration limit " + std::to_string(options.max_iterations) + " reached";
      break;
    }
    const double left = options.time_limit_s - clock.seconds();
    if (left <= 0) {
      exit = SolverExit::TimeLimit;
      reason = "time limit " + fmt(options.time_limit_s) + " s reached";
      break;
    }
    ++outer;
    const double gtol = omega * std::max(1.0, inf_norm(pv.g));
    prev_x = x;
    InnerResult ir = inner.minimise(x, mode == Mode::Penalty ? std::span<const double>() : std::span<const double>(lambda),
                                    rho, gtol, inner_budget, left);
    inner_total += ir.iterations;
    last_inner = std::string(inner.name()) + ": " + ir.message;

    evaluate_point(p, cl, x, pv);
    if (!pv.finite || ir.status == InnerResult::Status::NonFinite) {
      exit = SolverExit::Diverged;
      reason = "non-finite values at the iterate";
      break;
    }
    violation = units.violation(pv.c);
    for (int k = 0; k < m; ++k) lambda_plus[k] = (mode == Mode::Penalty ? 0.0 : lambda[k]) + rho * pv.c[k];
    jacobian_transpose_times(js, pv.jac, lambda_plus, jty);
    for (int i = 0; i < n; ++i) jty[i] += pv.g[i];
    kkt = units.gradient_norm(jty) / std::max(1.0, units.gradient_norm(pv.g));
    if (!std::isfinite(kkt) || !all_finite(lambda_plus)) {
      exit = SolverExit::Diverged;
      reason = "non-finite multipliers";
      break;
    }

    if (options.verbose)
      std::fprintf(stderr, "outer %3d  f %.10g  max|c| %.3e  kkt %.3e  rho %.3e  inner %d (%s)\n", outer,
                   pv.f / units.so, violation, kkt, rho, ir.iterations, ir.message.c_str());

    IterationRecord rec;
    rec.iteration = outer;
    rec.energy = pv.f / units.so;
    rec.max_violation = violation;
    rec.time_s = clock.seconds();
    rec.evaluations = 0;
    rec.kkt_residual = kkt;
    report.history.push_back(rec);
    if (observer) observer(rec);

    if (violation <= options.constraint_tolerance && kkt <= options.tolerance) {
      exit = SolverExit::Success;
      reason = "converged";
      break;
    }
    if (ir.status == InnerResult::Status::Failure) {
      exit = SolverExit::Failure;
      reason = "inner solver failed";
      break;
    }
    if (ir.status == InnerResult::Status::TimeLimit || clock.seconds() >= options.time_limit_s) {
      exit = SolverExit::TimeLimit;
      reason = "time limit " + fmt(options.time_limit_s) + " s reached";
      break;
    }

    // Next subproblem.
    const std::vector<double> old_lambda = lambda;
    const double old_rho = rho, old_omega = omega;
    if (mode == Mode::AugmentedLagrangian) {
      lambda = lambda_plus;
      if (violation > options.constraint_tolerance && violation > kSufficientDecrease * prev_violation)
        rho = std::min(alo.rho_growth * rho, rho_max);
    } else if (violation > options.constraint_tolerance) {
      rho = std::min(alo.rho_growth * rho, rho_max);
    }
    omega = std::max(omega_min, kOmegaFactor * omega);
    prev_violation = violation;
    // The inner solver could not move: the subproblems now differ only at rounding level.
    unmoved = x == prev_x ? unmoved + 1 : 0;
    if (x == prev_x && lambda == old_lambda && rho == old_rho && omega == old_omega) {
      exit = SolverExit::Failure;
      reason = "stalled: neither the point nor the subproblem changes any more (rounding level reached "
               "before the tolerances)";
      break;
    }
    if (unmoved >= kMaxUnmovedOuter) {
      exit = SolverExit::Failure;
      reason = "stalled: the inner solver made no step in " + std::to_string(unmoved) +
               " consecutive outer iterations (rounding level reached before the tolerances)";
      break;
    }
  }

  report.exit = exit;
  report.iterations = outer;
  report.wall_time_s = clock.seconds();
  std::ostringstream msg;
  msg << (mode == Mode::Penalty ? "quadratic penalty" : "augmented Lagrangian") << ": " << reason << " after "
      << outer << " outer iterations, " << inner_total << " inner iterations (" << inner.name()
      << "); max|c| " << fmt(violation) << ", relative Lagrangian gradient " << fmt(kkt) << ", rho " << fmt(rho0)
      << " (" << rho_rule << ") -> " << fmt(rho) << ", cap " << fmt(rho_max) << " (" << cap_rule << ")";
  if (!units.sx.empty()) msg << ", in the problem's unit-free scales";
  if (!last_inner.empty()) msg << "; last inner solve: " << last_inner;
  report.message = msg.str();
  return report;
}

template <class Body>
SolverReport guarded(Problem& p, const char* who, Body body) {
  try {
    return body();
  } catch (const std::exception& e) {
    SolverReport r;
    try {
      r = start_report(p);
    } catch (...) {
    }
    r.exit = SolverExit::Failure;
    r.message = std::string(who) + ": exception: " + e.what();
    return r;
  }
}

SolverReport refusal(Problem& p, std::string why) {
  SolverReport r = start_report(p);
  r.exit = SolverExit::Refused;
  r.message = std::move(why);
  return r;
}

// Runs the driver on the problem, or on its unit-free ScaledProblem, and maps the point back.
template <class MakeInner>
SolverReport solve_scaled(Problem& p, const SolverOptions& o, const AugmentedLagrangianOptions& alo,
                          const IterationObserver& obs, Mode mode, MakeInner make_inner) {
  std::unique_ptr<ScaledProblem> scaled = alo.scaled ? ScaledProblem::from_suggestion(p) : nullptr;
  Problem& solved = scaled ? static_cast<Problem&>(*scaled) : p;
  std::vector<double> cl, cu(solved.num_constraints());
  cl.assign(solved.num_constraints(), 0.0);
  solved.constraint_bounds(cl, cu);
  CallerUnits units;
  if (scaled) units = {scaled->objective_scale(), scaled->variable_scales(), scaled->constraint_scales()};
  auto inner = make_inner(solved, cl);
  SolverReport r = run_outer(solved, o, alo, units, obs, cl, *inner, mode);
  if (scaled) scaled->unscale(r.x);
  return r;
}

AugmentedLagrangianOptions read_options(const SolverOptions& o, const char* who, bool ceres, std::string& error) {
  AugmentedLagrangianOptions alo = AugmentedLagrangianOptions::FromSolverOptions(o, who, ceres, &error);
  if (error.empty()) alo.IsValid(&error);
  return alo;
}

#if ISS_WITH_CERES
SolverReport solve_ceres(Problem& p, const SolverOptions& o, const IterationObserver& obs, Mode mode) {
  const char* who = mode == Mode::Penalty ? "ceres-penalty" : "ceres-al";
  return guarded(p, who, [&] {
    std::string error;
    const AugmentedLagrangianOptions alo = read_options(o, who, true, error);
    if (!error.empty()) return refusal(p, "invalid options: " + error);
    std::vector<double> cl;
    if (auto why = check_equality_problem(p, cl)) return refusal(p, std::string(who) + ": " + *why);
    if (p.num_energy_residuals() <= 0)
      return refusal(p, std::string(who) +
                            ": the problem offers no least-squares form of its energy (num_energy_residuals() == 0)");
    return solve_scaled(p, o, alo, obs, mode, [&](Problem& solved, const std::vector<double>& levels) {
      auto inner = std::make_unique<CeresInner>(solved, levels, alo, o.verbose);
      if (mode == Mode::Penalty) inner->set_penalty_only();
      return inner;
    });
  });
}
#endif  // ISS_WITH_CERES

}  // namespace

AugmentedLagrangianOptions AugmentedLagrangianOptions::Defaults(const std::string& backend) {
  AugmentedLagrangianOptions o;
  if (backend == "ceres-al") o.linear_solver = CeresLinearSolver::DenseQr;
  if (backend == "gsl-al") o.rho0 = 1.0;
  return o;
}

AugmentedLagrangianOptions AugmentedLagrangianOptions::FromSolverOptions(const SolverOptions& options,
                                                                         const std::string& backend, bool ceres,
                                                                         std::string* error) {
  AugmentedLagrangianOptions o = Defaults(backend);
  OptionReader r(options.extra, backend);
  r.flag("scaled", o.scaled);
  r.number("rho0", o.rho0, 0.0, 1e20);
  r.number("rho_max", o.rho_max, 0.0, 1e20);
  r.number("rho_growth", o.rho_growth, 1.0, 1e6);
  r.integer("inner_max_iterations", o.inner_max_iterations, 0, std::numeric_limits<int>::max());
  if (ceres) {
    r.choice("linear_solver", o.linear_solver,
             {{"sparse_normal_cholesky", CeresLinearSolver::SparseNormalCholesky},
              {"dense_qr", CeresLinearSolver::DenseQr},
              {"dense_normal_cholesky", CeresLinearSolver::DenseNormalCholesky}});
    r.choice("trust_region", o.trust_region,
             {{"levenberg_marquardt", CeresTrustRegion::LevenbergMarquardt}, {"dogleg", CeresTrustRegion::Dogleg}});
  }
  if (error) *error = r.errors();
  return o;
}

bool AugmentedLagrangianOptions::IsValid(std::string* error) const {
  auto bad = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(rho0 >= 0) || !std::isfinite(rho0)) return bad("rho0 must be >= 0 (0: the start rule)");
  if (!(rho_max >= 0) || !std::isfinite(rho_max)) return bad("rho_max must be >= 0 (0: the derived cap)");
  if (rho_max > 0 && rho0 > rho_max) return bad("rho0 must not exceed rho_max");
  if (!(rho_growth > 1) || !std::isfinite(rho_growth)) return bad("rho_growth must be > 1");
  if (inner_max_iterations < 0) return bad("inner_max_iterations must be >= 0 (0: 10 x max_iterations)");
  return true;
}

#if ISS_WITH_CERES
SolverReport solve_with_ceres_al(Problem& p, const SolverOptions& o, const IterationObserver& obs) {
  return solve_ceres(p, o, obs, Mode::AugmentedLagrangian);
}

SolverReport solve_with_ceres_penalty(Problem& p, const SolverOptions& o, const IterationObserver& obs) {
  return solve_ceres(p, o, obs, Mode::Penalty);
}
#endif  // ISS_WITH_CERES

#if ISS_WITH_GSL
SolverReport solve_with_gsl_al(Problem& p, const SolverOptions& o, const IterationObserver& obs) {
  return guarded(p, "gsl-al", [&] {
    std::string error;
    const AugmentedLagrangianOptions alo = read_options(o, "gsl-al", false, error);
    if (!error.empty()) return refusal(p, "invalid options: " + error);
    std::vector<double> cl;
    if (auto why = check_equality_problem(p, cl)) return refusal(p, std::string("gsl-al: ") + *why);
    GslErrorHandlerOff quiet;
    return solve_scaled(p, o, alo, obs, Mode::AugmentedLagrangian,
                        [&](Problem& solved, const std::vector<double>& levels) {
                          return std::make_unique<GslInner>(solved, levels);
                        });
  });
}
#endif  // ISS_WITH_GSL

}  // namespace iss
