// NLopt 2.7 back-ends: LD_SLSQP, and AUGLAG(_EQ) around LD_LBFGS, on an iss::Problem.
//
// Both share one Evaluator, which
//   - evaluates c(x) once per point NLopt asks about and reuses it for every constraint block and
//     for the history record at that point (NLopt calls the objective and the constraints at the
//     same x, in either order, so the cache is keyed on the exact values of x);
//   - likewise evaluates the sparse Jacobian once per point and scatters it into NLopt's dense
//     row-major m x n gradient blocks;
//   - records one history entry per objective evaluation: NLopt has no notion of an iteration
//     visible from outside, so an "iteration" of these back-ends is an objective evaluation;
//   - turns a NaN or an exception from the problem (or the observer) into nlopt::forced_stop after
//     noting why, so NLopt stops cleanly and the report can say what happened.
#include "iss/solvers/nlopt_solvers.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <exception>
#include <new>
#include <nlopt.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace iss {
namespace {

// NLopt's maxeval counts objective evaluations (every one, line-search trials included, and for
// AUGLAG those of the inner optimizer too), not iterations. An SLSQP or L-BFGS iteration costs one
// evaluation when its line search accepts the first step and more when it backtracks; we allow two
// per requested iteration on average.
constexpr long kEvaluationsPerIteration = 2;

// Largest dense constraint-gradient block (rows x variables, doubles) handed to AUGLAG at once.
// NLopt's AUGLAG allocates n x (largest constraint block) doubles for constraint gradients, so
// one vector-valued constraint with all m rows would cost O(m n) memory; blocks of rows keep it
// bounded (32 MiB) without changing the method. (AUGLAG still costs O(m n) time per
// evaluation: it adds every row of every block to the gradient densely, sparse or not.)
constexpr long kMaxAuglagBlockDoubles = 1L << 22;

int evaluation_budget(int max_iterations) {
  const long b = kEvaluationsPerIteration * std::max(1L, static_cast<long>(max_iterations));
  return static_cast<int>(std::min<long>(b, INT_MAX));
}

const char* result_name(nlopt::result r) { return nlopt_result_to_string(static_cast<nlopt_result>(r)); }

// One NLopt (vector-valued) constraint: output k is sign[k] * (c[row[k]] - bound[k]), so that
// equalities read c - cl = 0 and inequalities c - cu <= 0, cl - c <= 0.
struct ConstraintBlock {
  std::vector<int> row;
  std::vector<double> sign, bound;
  // Where each Jacobian triplet lands in the dense row-major block: triplet index, k * n + col, sign.
  struct Scatter {
    int triplet;
    long pos;
    double sign;
  };
  std::vector<Scatter> scatter;
  class Evaluator* eval = nullptr;

  int size() const { return static_cast<int>(row.size()); }
};

class Evaluator {
 public:
  Evaluator(Problem& p, const IterationObserver& observer, SolverReport& report, const Stopwatch& clock)
      : p_(p), n_(p.num_variables()), m_(p.num_constraints()), observer_(observer), report_(report), clock_(clock) {
    cl_.resize(m_);
    cu_.resize(m_);
    if (m_ > 0) p_.constraint_bounds(cl_, cu_);
    c_.resize(m_);
    jac_.resize(p_.jacobian_structure().size());
  }

  int n() const { return n_; }
  int m() const { return m_; }
  long evaluations() const { return evaluations_; }
  bool diverged() const { return diverged_; }
  const std::string& failure() const { return failure_; }
  bool stopped() const { return !failure_.empty(); }

  // Rows with cl == cu (finite) go to `eq`; the finite sides of the other rows go to `ineq`.
  // Each list is cut into blocks of at most `max_rows` rows.
  void build_blocks(int max_rows, std::vector<ConstraintBlock>& eq, std::vector<ConstraintBlock>& ineq) {
    auto push = [&](std::vector<ConstraintBlock>& blocks, int r, double sign, double bound) {
      if (blocks.empty() || blocks.back().size() >= max_rows) blocks.emplace_back();
      auto& b = blocks.back();
      b.row.push_back(r);
      b.sign.push_back(sign);
      b.bound.push_back(bound);
    };
    for (int r = 0; r < m_; ++r) {
      if (cl_[r] == cu_[r] && std::isfinite(cl_[r])) {
        push(eq, r, 1.0, cl_[r]);
        continue;
      }
      if (std::isfinite(cu_[r])) push(ineq, r, 1.0, cu_[r]);
      if (std::isfinite(cl_[r])) push(ineq, r, -1.0, cl_[r]);
    }
    // Which block outputs each problem row feeds: one, or two for a row bounded on both sides.
    struct Output {
      ConstraintBlock* block;
      int k;
    };
    std::vector<Output> first(m_, Output{nullptr, 0}), second(m_, Output{nullptr, 0});
    for (auto* blocks : {&eq, &ineq})
      for (auto& b : *blocks) {
        b.eval = this;
        for (int k = 0; k < b.size(); ++k) (first[b.row[k]].block ? second : first)[b.row[k]] = Output{&b, k};
      }
    const auto& js = p_.jacobian_structure();
    for (int t = 0; t < static_cast<int>(js.size()); ++t)
      for (const Output& o : {first[js[t].row], second[js[t].row]})
        if (o.block) o.block->scatter.push_back({t, static_cast<long>(o.k) * n_ + js[t].col, o.block->sign[o.k]});
  }

  double objective(const double* x, double* grad) {
    // NLopt's L-BFGS does not look at the force-stop flag, so AUGLAG's inner loop may keep calling
    // after we asked it to stop; it gets no further evaluations of the problem.
    if (stopped()) throw nlopt::forced_stop();
    const std::span<const double> xs(x, n_);
    double f = 0;
    try {
      f = p_.energy(xs);
      if (grad) p_.gradient(xs, std::span<double>(grad, n_));
      const auto& c = constraints_at(x);
      IterationRecord rec;
      rec.iteration = static_cast<int>(evaluations_);
      rec.energy = f;
      rec.max_violation = m_ > 0 ? max_violation(c, cl_, cu_) : 0.0;
      rec.time_s = clock_.seconds();
      rec.evaluations = 0;
      ++evaluations_;
      report_.history.push_back(rec);
      if (observer_) observer_(rec);
    } catch (const std::exception& e) {
      fail(std::string("evaluation threw: ") + e.what());
    } catch (...) {
      fail("evaluation threw an unknown exception");
    }
    if (std::isnan(f)) diverge("energy is NaN at evaluation " + std::to_string(evaluations_ - 1));
    if (grad && std::any_of(grad, grad + n_, [](double g) { return std::isnan(g); }))
      diverge("energy gradient has NaN entries at evaluation " + std::to_string(evaluations_ - 1));
    return f;
  }

  void block_values(const ConstraintBlock& b, double* result, const double* x, double* grad) {
    if (stopped()) throw nlopt::forced_stop();
    try {
      const auto& c = constraints_at(x);
      for (int k = 0; k < b.size(); ++k) result[k] = b.sign[k] * (c[b.row[k]] - b.bound[k]);
      if (grad) {
        const auto& J = jacobian_at(x);
        std::fill(grad, grad + static_cast<long>(b.size()) * n_, 0.0);
        for (const auto& s : b.scatter) grad[s.pos] += s.sign * J[s.triplet];
      }
    } catch (const std::exception& e) {
      fail(std::string("constraint evaluation threw: ") + e.what());
    } catch (...) {
      fail("constraint evaluation threw an unknown exception");
    }
    if (std::any_of(result, result + b.size(), [](double v) { return std::isnan(v); }))
      diverge("constraints are NaN at a trial point");
  }

 private:
  static bool same_point(const std::vector<double>& cached, const double* x) {
    return !cached.empty() && std::equal(cached.begin(), cached.end(), x);
  }

  const std::vector<double>& constraints_at(const double* x) {
    if (m_ > 0 && !same_point(c_at_, x)) {
      c_at_.clear();  // stays invalid if the evaluation throws
      p_.constraints(std::span<const double>(x, n_), c_);
      c_at_.assign(x, x + n_);
    }
    return c_;
  }

  const std::vector<double>& jacobian_at(const double* x) {
    if (!same_point(jac_at_, x)) {
      jac_at_.clear();
      p_.jacobian_values(std::span<const double>(x, n_), jac_);
      jac_at_.assign(x, x + n_);
    }
    return jac_;
  }

  [[noreturn]] void fail(std::string why) {
    if (!stopped()) failure_ = std::move(why);
    throw nlopt::forced_stop();
  }
  [[noreturn]] void diverge(std::string why) {
    if (!stopped()) {
      diverged_ = true;
      failure_ = std::move(why);
    }
    throw nlopt::forced_stop();
  }

  Problem& p_;
  const int n_, m_;
  const IterationObserver& observer_;
  SolverReport& report_;
  const Stopwatch& clock_;
  std::vector<double> cl_, cu_;
  std::vector<double> c_, c_at_;
  std::vector<double> jac_, jac_at_;
  long evaluations_ = 0;
  bool diverged_ = false;
  std::string failure_;
};

// The C callbacks: NLopt's C++ wrapper catches what they throw and re-throws after optimize().
double objective_cb(unsigned, const double* x, double* grad, void* data) {
  return static_cast<Evaluator*>(data)->objective(x, grad);
}
void block_cb(unsigned, double* result, unsigned, const double* x, double* grad, void* data) {
  const auto* b = static_cast<const ConstraintBlock*>(data);
  b->eval->block_values(*b, result, x, grad);
}

void set_bounds(Problem& p, nlopt::opt& opt) {
  const int n = p.num_variables();
  std::vector<double> lo(n), hi(n);
  p.variable_bounds(lo, hi);
  // NLopt reads +-HUGE_VAL (= +-inf) as "no bound"; only pass bounds when there are some.
  if (std::any_of(lo.begin(), lo.end(), [](double v) { return std::isfinite(v); })) opt.set_lower_bounds(lo);
  if (std::any_of(hi.begin(), hi.end(), [](double v) { return std::isfinite(v); })) opt.set_upper_bounds(hi);
}

void add_blocks(nlopt::opt& opt, std::vector<ConstraintBlock>& blocks, bool equality, double tol) {
  for (auto& b : blocks) {
    const std::vector<double> tols(b.size(), tol);
    if (equality)
      opt.add_equality_mconstraint(block_cb, &b, tols);
    else
      opt.add_inequality_mconstraint(block_cb, &b, tols);
  }
}

SolverExit exit_of(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
    case nlopt::STOPVAL_REACHED:
    case nlopt::FTOL_REACHED:
    case nlopt::XTOL_REACHED: return SolverExit::Success;
    case nlopt::MAXEVAL_REACHED: return SolverExit::IterationLimit;
    case nlopt::MAXTIME_REACHED: return SolverExit::TimeLimit;
    default: return SolverExit::Failure;
  }
}

// Runs `opt` from report.x (the start point) and fills exit and message. NLopt writes its best
// point into x even when optimize() throws, so report.x is always what NLopt left there.
void run(nlopt::opt& opt, const char* algorithm, Evaluator& ev, SolverReport& report) {
  const std::string who = std::string("NLopt ") + algorithm + ": ";
  double f = 0;
  std::string thrown;
  try {
    const nlopt::result r = opt.optimize(report.x, f);
    report.exit = exit_of(r);
    report.message = who + result_name(r);
    return;
  } catch (const nlopt::roundoff_limited& e) {
    thrown = e.what();
  } catch (const nlopt::forced_stop& e) {
    thrown = e.what();
  } catch (const std::bad_alloc& e) {
    thrown = std::string("out of memory (") + e.what() + ")";
  } catch (const std::exception& e) {  // runtime_error (FAILURE), invalid_argument (INVALID_ARGS)
    thrown = e.what();
  }
  const nlopt::result r = opt.last_optimize_result();
  report.message = who + result_name(r) + " (" + thrown + ")";
  report.exit = SolverExit::Failure;
  if (!ev.failure().empty()) {
    report.message += ": " + ev.failure();
    if (ev.diverged()) report.exit = SolverExit::Diverged;
  }
}


void finish(SolverReport& report, const Evaluator& ev, const Stopwatch& clock) {
  // "Iterations" of the NLopt back-ends are objective evaluations (see the top of this file).
  report.iterations = static_cast<int>(std::min<long>(ev.evaluations(), INT_MAX));
  report.wall_time_s = clock.seconds();
}

// Anything thrown while setting NLopt up (bad bounds, allocation) ends here, not in the caller.
template <class Body>
SolverReport guarded(Problem& problem, const char* algorithm, Body body) {
  const Stopwatch clock;
  SolverReport report;
  report.x.resize(problem.num_variables());
  try {
    problem.start_point(report.x);
    body(report, clock);
  } catch (const std::exception& e) {
    report.exit = SolverExit::Failure;
    report.message = std::string("NLopt ") + algorithm + ": setup failed (" + e.what() + ")";
    report.wall_time_s = clock.seconds();
  }
  return report;
}

}  // namespace

SolverReport solve_with_nlopt_slsqp(Problem& problem, const SolverOptions& options, const IterationObserver& observer) {
  const int n = problem.num_variables();
  if (n > kSlsqpMaxVariables) {
    // SLSQP keeps a dense n x n quasi-Newton matrix and solves dense least-squares subproblems:
    // O(n^2) memory, O(n^3) time per iteration. Refuse before anything of that size exists.
    // (Even below the limit an iteration is slow: measured here, one SLSQP iteration took about
    // 10 CPU-seconds at 1200 variables and 2 CPU-minutes at 1998. NLopt checks maxtime only
    // between evaluations, so a single iteration can overrun time_limit_s.)
    SolverReport report;
    report.x.resize(n);
    problem.start_point(report.x);
    report.exit = SolverExit::Refused;
    report.message = "NLopt LD_SLSQP refused: " + std::to_string(n) + " variables is more than its limit of " +
                     std::to_string(kSlsqpMaxVariables) +
                     " (dense SQP: O(n^2) memory and O(n^3) work per iteration)";
    return report;
  }
  return guarded(problem, "LD_SLSQP", [&](SolverReport& report, const Stopwatch& clock) {
    Evaluator ev(problem, observer, report, clock);
    std::vector<ConstraintBlock> eq, ineq;
    ev.build_blocks(std::max(1, ev.m()), eq, ineq);  // one vector-valued constraint of each kind

    nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
    opt.set_min_objective(objective_cb, &ev);
    add_blocks(opt, eq, true, options.constraint_tolerance);
    add_blocks(opt, ineq, false, options.constraint_tolerance);
    set_bounds(problem, opt);
    opt.set_ftol_rel(options.tolerance);
    opt.set_xtol_rel(options.tolerance);
    opt.set_maxeval(evaluation_budget(options.max_iterations));  // objective evaluations, see above
    if (options.time_limit_s > 0) opt.set_maxtime(options.time_limit_s);

    run(opt, "LD_SLSQP", ev, report);
    finish(report, ev, clock);
  });
}

SolverReport solve_with_nlopt_auglag(Problem& problem, const SolverOptions& options, const IterationObserver& observer) {
  const int n = problem.num_variables();
  return guarded(problem, "AUGLAG", [&](SolverReport& report, const Stopwatch& clock) {
    Evaluator ev(problem, observer, report, clock);
    std::vector<ConstraintBlock> eq, ineq;
    const long rows = std::max(1L, kMaxAuglagBlockDoubles / std::max(1, n));
    ev.build_blocks(static_cast<int>(std::min<long>(rows, INT_MAX)), eq, ineq);

    // AUGLAG_EQ puts only the equalities into the augmented Lagrangian and hands inequalities to
    // the inner optimizer, which L-BFGS cannot take; with inequality rows use AUGLAG (both in).
    const auto algorithm = ineq.empty() ? nlopt::AUGLAG_EQ : nlopt::AUGLAG;
    const int budget = evaluation_budget(options.max_iterations);

    // NLopt sets no stopping criterion by default, for the inner optimizer either: without these
    // every subproblem would run until the outer budget is spent.
    nlopt::opt local(nlopt::LD_LBFGS, static_cast<unsigned>(n));
    local.set_ftol_rel(options.tolerance);
    local.set_xtol_rel(options.tolerance);
    // One subproblem may use half the budget, so there is always room for more than one
    // multiplier update (AUGLAG additionally caps each subproblem at what is left of the total).
    local.set_maxeval(std::max(1, budget / 2));
    if (options.lbfgs_history > 0) local.set_vector_storage(static_cast<unsigned>(options.lbfgs_history));

    nlopt::opt opt(algorithm, static_cast<unsigned>(n));
    opt.set_local_optimizer(local);  // copies `local`, so it is configured first
    opt.set_min_objective(objective_cb, &ev);
    add_blocks(opt, eq, true, options.constraint_tolerance);
    add_blocks(opt, ineq, false, options.constraint_tolerance);
    set_bounds(problem, opt);
    opt.set_ftol_rel(options.tolerance);
    opt.set_xtol_rel(options.tolerance);
    opt.set_maxeval(budget);  // all objective evaluations, inner ones included
    if (options.time_limit_s > 0) opt.set_maxtime(options.time_limit_s);

    run(opt, ineq.empty() ? "AUGLAG_EQ" : "AUGLAG", ev, report);
    finish(report, ev, clock);
  });
}

}  // namespace iss
