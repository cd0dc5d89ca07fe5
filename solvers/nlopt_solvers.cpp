// NLopt 2.7 back-ends: LD_SLSQP, and AUGLAG(_EQ) around a gradient-based inner optimiser, on an
// iss::Problem (what they add to NLopt, and why: nlopt_solvers.hpp).
//
// Both share one Evaluator, which
//   - evaluates c(x) once per point NLopt asks about and reuses it for every constraint block and
//     for the history record at that point (NLopt calls the objective and the constraints at the
//     same x, in either order, so the cache is keyed on the exact values of x);
//   - likewise evaluates the sparse Jacobian once per point and scatters it into NLopt's dense
//     row-major m x n gradient blocks;
//   - records history entries in the caller's units, indexed by objective evaluation: NLopt has no
//     notion of an iteration visible from outside, so an "iteration" of these back-ends is an
//     objective evaluation (every one of the first 2000 is recorded, then ever fewer: recorded());
//   - recognises the iterates among the evaluations (SLSQP: an evaluation with a gradient, i.e. the
//     first trial of a line search or its accepted point; AUGLAG with a gradient-based inner
//     optimiser: an evaluation without one, which auglag.c makes only at its start and after each
//     subproblem) and applies the adapter's stopping tests there;
//   - turns a NaN or an exception from the problem (or the observer) into nlopt::forced_stop after
//     noting why, so NLopt stops cleanly and the report can say what happened.
#include "iss/solvers/nlopt_solvers.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <exception>
#include <memory>
#include <new>
#include <nlopt.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "iss/solvers/option_reader.hpp"
#include "iss/verdict.hpp"

namespace iss {

const char* to_string(NloptInner a) {
  switch (a) {
    case NloptInner::Lbfgs: return "lbfgs";
    case NloptInner::TnewtonPrecondRestart: return "tnewton_precond_restart";
    case NloptInner::TnewtonPrecond: return "tnewton_precond";
    case NloptInner::Tnewton: return "tnewton";
    case NloptInner::Var2: return "var2";
    case NloptInner::Ccsaq: return "ccsaq";
    case NloptInner::Mma: return "mma";
  }
  return "?";
}

namespace {

// Relative tolerances below this are rounding noise; 0 switches a test off.
constexpr double kMaxRelativeTolerance = 1.0;

bool fail_with(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

// The options both NLopt adapters share: scaling, NLopt's own relative stops, the stationarity stop.
template <class Options>
void read_outer_options(OptionReader& r, Options& o) {
  r.flag("scaled", o.scaled);
  r.number("ftol_rel", o.ftol_rel, 0.0, kMaxRelativeTolerance);
  r.number("xtol_rel", o.xtol_rel, 0.0, kMaxRelativeTolerance);
  r.flag("stationarity_stop", o.stationarity_stop);
  r.number("stationarity_tolerance", o.stationarity_tolerance, 0.0, kMaxRelativeTolerance);
}

}  // namespace

NloptSlsqpOptions NloptSlsqpOptions::FromSolverOptions(const SolverOptions& options, std::string* error) {
  NloptSlsqpOptions o;
  OptionReader r(options.extra, "nlopt-slsqp");
  read_outer_options(r, o);
  if (error) *error = r.errors();
  return o;
}

bool NloptSlsqpOptions::IsValid(std::string* error) const {
  if (!(ftol_rel >= 0 && ftol_rel <= kMaxRelativeTolerance)) return fail_with(error, "ftol_rel must be in [0, 1]");
  if (!(xtol_rel >= 0 && xtol_rel <= kMaxRelativeTolerance)) return fail_with(error, "xtol_rel must be in [0, 1]");
  return true;
}

NloptAuglagOptions NloptAuglagOptions::FromSolverOptions(const SolverOptions& options, std::string* error) {
  NloptAuglagOptions o;
  OptionReader r(options.extra, "nlopt-auglag");
  r.choice("inner", o.inner,
           {{"lbfgs", NloptInner::Lbfgs},
            {"tnewton_precond_restart", NloptInner::TnewtonPrecondRestart},
            {"tnewton_precond", NloptInner::TnewtonPrecond},
            {"tnewton", NloptInner::Tnewton},
            {"var2", NloptInner::Var2},
            {"ccsaq", NloptInner::Ccsaq},
            {"mma", NloptInner::Mma}});
  r.number("inner_ftol_rel", o.inner_ftol_rel, 0.0, kMaxRelativeTolerance);
  r.number("inner_xtol_rel", o.inner_xtol_rel, 0.0, kMaxRelativeTolerance);
  r.integer("inner_vector_storage", o.inner_vector_storage, 0, 1000);
  read_outer_options(r, o);
  if (error) *error = r.errors();
  return o;
}

bool NloptAuglagOptions::IsValid(std::string* error) const {
  for (double t : {inner_ftol_rel, inner_xtol_rel, ftol_rel, xtol_rel})
    if (!(t >= 0 && t <= kMaxRelativeTolerance)) return fail_with(error, "relative tolerances must be in [0, 1]");
  // Without any inner stopping test every subproblem would run until the whole budget is spent.
  if (inner_ftol_rel == 0 && inner_xtol_rel == 0)
    return fail_with(error, "inner_ftol_rel and inner_xtol_rel cannot both be 0 (the subproblems would never end)");
  if (inner_vector_storage < 0) return fail_with(error, "inner_vector_storage must be >= 0");
  return true;
}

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

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// One NLopt (vector-valued) constraint: output k is sign[k] * (c[row[k]] - bound[k]), so that
// equalities read c - cl = 0 and inequalities c - cu <= 0, cl - c <= 0.
struct ConstraintBlock {
  std::vector<int> row;
  std::vector<double> sign, bound, tol;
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

// Which evaluations are the iterates at which the adapter's stopping tests apply.
enum class IterateKind { WithGradient, WithoutGradient };

// The adapter's stopping tests, in the caller's units.
struct StopTests {
  bool stationarity = false;  // only on equality-only problems without bounds
  double tolerance = 0;       // relative stationarity residual
  double ftol_rel = 0, xtol_rel = 0;
};

class Evaluator {
 public:
  // `solved` is what NLopt sees (the caller's problem or its ScaledProblem); `caller` the problem in
  // the caller's units (for the stationarity test); `scaled` the scaling, or null.
  Evaluator(Problem& solved, Problem& caller, const ScaledProblem* scaled, double constraint_tolerance,
            IterateKind iterate_kind, StopTests tests, const IterationObserver& observer, SolverReport& report,
            const Stopwatch& clock)
      : p_(solved), caller_(caller), scaled_(scaled), n_(solved.num_variables()), m_(solved.num_constraints()),
        ctol_(constraint_tolerance), iterate_kind_(iterate_kind), tests_(tests), observer_(observer),
        report_(report), clock_(clock) {
    cl_.resize(m_);
    cu_.resize(m_);
    if (m_ > 0) p_.constraint_bounds(cl_, cu_);
    row_scale_.assign(m_, 1.0);
    if (scaled_) row_scale_ = scaled_->constraint_scales();
    c_.resize(m_);
    jac_.resize(p_.jacobian_structure().size());
  }

  int n() const { return n_; }
  int m() const { return m_; }
  // NLopt checks maxtime only between iterations of some algorithms; the Evaluator also stops at it.
  void set_time_limit(double seconds) { time_limit_s_ = seconds; }
  bool timed_out() const { return timed_out_; }
  long evaluations() const { return evaluations_; }
  bool diverged() const { return diverged_; }
  const std::string& failure() const { return failure_; }
  bool stopped() const { return !failure_.empty() || done_; }
  // The adapter's own stop (a test passed): the point, and why.
  bool done() const { return done_; }
  const std::vector<double>& done_point() const { return done_x_; }
  const std::string& done_reason() const { return done_reason_; }
  // The last iterate seen (empty if none after the start).
  const std::vector<double>& last_iterate() const { return last_x_; }
  double last_iterate_violation() const { return last_violation_; }
  int iterates() const { return iterates_; }

  // Rows with cl == cu (finite) go to `eq`; the finite sides of the other rows go to `ineq`.
  // Each list is cut into blocks of at most `max_rows` rows. Each row's tolerance is the caller's,
  // in the solved units.
  void build_blocks(int max_rows, std::vector<ConstraintBlock>& eq, std::vector<ConstraintBlock>& ineq) {
    auto push = [&](std::vector<ConstraintBlock>& blocks, int r, double sign, double bound) {
      if (blocks.empty() || blocks.back().size() >= max_rows) blocks.emplace_back();
      auto& b = blocks.back();
      b.row.push_back(r);
      b.sign.push_back(sign);
      b.bound.push_back(bound);
      b.tol.push_back(ctol_ * row_scale_[r]);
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
    // NLopt's inner optimisers do not look at the force-stop flag (raised by the first exception, in
    // nlopt.hpp), so AUGLAG's inner loop keeps calling after we asked it to stop, and the TNEWTON
    // codes (luksan) loop without end on the HUGE_VAL that a throwing callback returns. So once
    // stopped, the problem is not evaluated again and every call sees the last energy and gradient
    // again: no step can decrease it, so every inner optimiser's line search fails and it returns.
    // (A zero gradient instead makes TNEWTON divide 0 by 0 and loop on NaN.)
    if (stopped()) {
      if (grad) {
        if (static_cast<int>(frozen_g_.size()) == n_) std::copy(frozen_g_.begin(), frozen_g_.end(), grad);
        else std::fill(grad, grad + n_, 1.0);
      }
      return frozen_f_;
    }
    if (time_limit_s_ > 0 && clock_.seconds() > time_limit_s_) {
      timed_out_ = true;
      fail("time limit of " + fmt(time_limit_s_) + " s reached");
    }
    const std::span<const double> xs(x, n_);
    double f = 0;
    try {
      f = p_.energy(xs);
      if (grad) p_.gradient(xs, std::span<double>(grad, n_));
      const auto& c = constraints_at(x);
      IterationRecord rec;
      rec.iteration = static_cast<int>(std::min<long>(evaluations_, INT_MAX));
      rec.energy = scaled_ ? f / scaled_->objective_scale() : f;
      rec.max_violation = caller_violation(c);
      rec.time_s = clock_.seconds();
      rec.evaluations = 0;
      if (recorded(evaluations_)) {
        report_.history.push_back(rec);
        if (observer_) observer_(rec);
      }
      ++evaluations_;
      const bool is_iterate = (grad != nullptr) == (iterate_kind_ == IterateKind::WithGradient);
      if (is_iterate && std::isfinite(f)) at_iterate(xs, f, rec.max_violation);
    } catch (const nlopt::forced_stop&) {
      throw;
    } catch (const std::exception& e) {
      fail(std::string("evaluation threw: ") + e.what());
    } catch (...) {
      fail("evaluation threw an unknown exception");
    }
    if (std::isfinite(f)) frozen_f_ = f;
    if (grad && std::all_of(grad, grad + n_, [](double g) { return std::isfinite(g); })) frozen_g_.assign(grad, grad + n_);
    if (std::isnan(f)) diverge("energy is NaN at evaluation " + std::to_string(evaluations_ - 1));
    if (grad && std::any_of(grad, grad + n_, [](double g) { return std::isnan(g); }))
      diverge("energy gradient has NaN entries at evaluation " + std::to_string(evaluations_ - 1));
    return f;
  }

  void block_values(const ConstraintBlock& b, double* result, const double* x, double* grad) {
    if (stopped()) {  // flat, as the objective (above)
      std::fill(result, result + b.size(), 0.0);
      if (grad) std::fill(grad, grad + static_cast<long>(b.size()) * n_, 0.0);
      return;
    }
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

  // Which evaluations get a history record: every one of the first kDenseRecords, then every 2^k-th
  // with 2^k growing like the count / kDenseRecords, so a run of a million evaluations (a 60 s
  // budget) keeps about ten thousand records, evenly spread on a log scale of the evaluation count.
  static bool recorded(long k) {
    if (k < kDenseRecords) return true;
    long stride = 1;
    while (stride * kDenseRecords <= k) stride *= 2;
    return k % stride == 0;
  }
  static constexpr long kDenseRecords = 2000;

  // Largest violation in the caller's units (rows scaled back).
  double caller_violation(const std::vector<double>& c) const {
    double v = 0.0;
    for (int k = 0; k < m_; ++k) {
      if (!std::isfinite(c[k])) return std::numeric_limits<double>::infinity();
      v = std::max({v, (cl_[k] - c[k]) / row_scale_[k], (c[k] - cu_[k]) / row_scale_[k]});
    }
    return v;
  }

  // The adapter's tests at an iterate: stationarity, then ftol / xtol against the previous feasible
  // iterate. A passed test ends the solve at this point.
  void at_iterate(std::span<const double> x, double f, double violation) {
    ++iterates_;
    last_x_.assign(x.begin(), x.end());
    last_violation_ = violation;
    if (!(violation <= ctol_)) {
      have_prev_ = false;
      return;
    }
    if (tests_.stationarity) {
      const double r = caller_stationarity(x);
      if (r <= tests_.tolerance) return finish_at(x, "stationarity test passed: relative residual " + fmt(r) +
                                                         " <= " + fmt(tests_.tolerance) + " at violation " +
                                                         fmt(violation));
    }
    if (have_prev_) {
      if (tests_.ftol_rel > 0 && std::abs(f - prev_f_) <= tests_.ftol_rel * std::abs(f))
        return finish_at(x, "ftol_rel " + fmt(tests_.ftol_rel) + " reached at a feasible iterate");
      if (tests_.xtol_rel > 0) {
        bool small = true;
        for (int i = 0; i < n_ && small; ++i) small = std::abs(x[i] - prev_x_[i]) <= tests_.xtol_rel * std::abs(x[i]);
        if (small) return finish_at(x, "xtol_rel " + fmt(tests_.xtol_rel) + " reached at a feasible iterate");
      }
    }
    have_prev_ = true;
    prev_f_ = f;
    prev_x_.assign(x.begin(), x.end());
  }

  // |g + A^T lambda|_inf / max(1, |g|_inf) at x, least-squares lambda, in the caller's units.
  double caller_stationarity(std::span<const double> x) {
    std::vector<double> xc(x.begin(), x.end());
    if (scaled_) scaled_->unscale(xc);
    std::vector<double> g(n_), jv(caller_.jacobian_structure().size());
    caller_.gradient(xc, g);
    caller_.jacobian_values(xc, jv);
    const std::vector<bool> eq(m_, true);
    const auto r = stationarity_residual(n_, caller_.jacobian_structure(), jv, g, eq);
    double rn = 0, gn = 0;
    for (int i = 0; i < n_; ++i) rn = std::max(rn, std::abs(r[i])), gn = std::max(gn, std::abs(g[i]));
    return rn / std::max(1.0, gn);
  }

  [[noreturn]] void finish_at(std::span<const double> x, std::string why) {
    done_ = true;
    done_x_.assign(x.begin(), x.end());
    done_reason_ = std::move(why);
    throw nlopt::forced_stop();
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
  Problem& caller_;
  const ScaledProblem* scaled_;
  const int n_, m_;
  const double ctol_;
  const IterateKind iterate_kind_;
  const StopTests tests_;
  const IterationObserver& observer_;
  SolverReport& report_;
  const Stopwatch& clock_;
  std::vector<double> cl_, cu_, row_scale_;
  std::vector<double> c_, c_at_;
  std::vector<double> jac_, jac_at_;
  long evaluations_ = 0;
  bool diverged_ = false;
  std::string failure_;
  bool done_ = false;
  std::vector<double> done_x_;
  std::string done_reason_;
  int iterates_ = 0;
  std::vector<double> last_x_;
  double last_violation_ = 0;
  bool have_prev_ = false;
  double prev_f_ = 0;
  double frozen_f_ = 0;
  std::vector<double> frozen_g_;
  double time_limit_s_ = 0;
  bool timed_out_ = false;
  std::vector<double> prev_x_;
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

bool has_bounds(Problem& p) {
  const int n = p.num_variables();
  std::vector<double> lo(n), hi(n);
  p.variable_bounds(lo, hi);
  return std::any_of(lo.begin(), lo.end(), [](double v) { return std::isfinite(v); }) ||
         std::any_of(hi.begin(), hi.end(), [](double v) { return std::isfinite(v); });
}

void add_blocks(nlopt::opt& opt, std::vector<ConstraintBlock>& blocks, bool equality) {
  for (auto& b : blocks) {
    if (equality)
      opt.add_equality_mconstraint(block_cb, &b, b.tol);
    else
      opt.add_inequality_mconstraint(block_cb, &b, b.tol);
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

// Runs `opt` from x (the start point, in the solved units) and fills exit and message; x receives
// the returned point (see the header: the adapter's stop point, NLopt's, or the last iterate).
void run(nlopt::opt& opt, const char* algorithm, const char* iterate_name, Evaluator& ev, std::vector<double>& x,
         SolverReport& report) {
  const std::string who = std::string("NLopt ") + algorithm + ": ";
  const std::vector<double> start = x;
  double f = 0;
  std::string thrown;
  bool threw = false;
  try {
    const nlopt::result r = opt.optimize(x, f);
    report.exit = exit_of(r);
    report.message = who + result_name(r);
  } catch (const nlopt::roundoff_limited& e) {
    thrown = e.what(), threw = true;
  } catch (const nlopt::forced_stop& e) {
    thrown = e.what(), threw = true;
  } catch (const std::bad_alloc& e) {
    thrown = std::string("out of memory (") + e.what() + ")", threw = true;
  } catch (const std::exception& e) {  // runtime_error (FAILURE), invalid_argument (INVALID_ARGS)
    thrown = e.what(), threw = true;
  }
  if (ev.done()) {
    x = ev.done_point();
    report.exit = SolverExit::Success;
    report.message = who + "stopped by the adapter: " + ev.done_reason();
  } else if (threw) {
    const nlopt::result r = opt.last_optimize_result();
    report.message = who + result_name(r) + " (" + thrown + ")";
    report.exit = SolverExit::Failure;
    if (!ev.failure().empty()) {
      report.message += ": " + ev.failure();
      if (ev.diverged()) report.exit = SolverExit::Diverged;
      if (ev.timed_out()) report.exit = SolverExit::TimeLimit;
    }
  }
  if (!ev.done() && x == start && ev.iterates() <= 1 && threw)
    report.message += "; NLopt returned its start point and there is no later " + std::string(iterate_name) +
                      " to return (its first subproblem or step failed)";
  if (!ev.done() && x == start && !ev.last_iterate().empty() && ev.last_iterate() != start) {
    x = ev.last_iterate();
    report.message += "; NLopt returned its start point, so the adapter returns its last " + std::string(iterate_name) +
                      " instead (of " + std::to_string(ev.iterates()) + ", violation " +
                      fmt(ev.last_iterate_violation()) + ")";
  }
  report.message += "; " + std::to_string(ev.iterates()) + " " + iterate_name + "s";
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

// The pipeline hands a subproblem what is left of its stage's budget; nothing left means no run
// (NLopt would read a maxtime of 0 as "no limit").
SolverReport out_of_time(Problem& problem, const char* algorithm) {
  SolverReport report;
  report.x.resize(problem.num_variables());
  problem.start_point(report.x);
  report.exit = SolverExit::TimeLimit;
  report.message = std::string("NLopt ") + algorithm + ": no time left in the budget (time_limit_s <= 0)";
  return report;
}

SolverReport refused(Problem& problem, std::string why) {
  SolverReport report;
  report.x.resize(problem.num_variables());
  problem.start_point(report.x);
  report.exit = SolverExit::Refused;
  report.message = std::move(why);
  return report;
}

// The problem the adapter hands NLopt: the caller's, or its unit-free ScaledProblem.
struct Solved {
  std::unique_ptr<ScaledProblem> scaled;
  Problem* problem = nullptr;
  Solved(Problem& caller, bool want_scaled) {
    if (want_scaled) scaled = ScaledProblem::from_suggestion(caller);
    problem = scaled ? static_cast<Problem*>(scaled.get()) : &caller;
  }
  void to_caller(std::vector<double>& x) const {
    if (scaled) scaled->unscale(x);
  }
  std::vector<double> start() const {
    std::vector<double> x(problem->num_variables());
    problem->start_point(x);
    return x;
  }
};

// The stationarity test needs multipliers of equalities only and no active bounds.
bool equality_only(Problem& p) {
  const int m = p.num_constraints();
  std::vector<double> cl(m), cu(m);
  if (m > 0) p.constraint_bounds(cl, cu);
  for (int k = 0; k < m; ++k)
    if (!(cl[k] == cu[k]) || !std::isfinite(cl[k])) return false;
  return !has_bounds(p);
}

nlopt::algorithm nlopt_algorithm(NloptInner a) {
  switch (a) {
    case NloptInner::Lbfgs: return nlopt::LD_LBFGS;
    case NloptInner::TnewtonPrecondRestart: return nlopt::LD_TNEWTON_PRECOND_RESTART;
    case NloptInner::TnewtonPrecond: return nlopt::LD_TNEWTON_PRECOND;
    case NloptInner::Tnewton: return nlopt::LD_TNEWTON;
    case NloptInner::Var2: return nlopt::LD_VAR2;
    case NloptInner::Ccsaq: return nlopt::LD_CCSAQ;
    case NloptInner::Mma: return nlopt::LD_MMA;
  }
  return nlopt::LD_LBFGS;
}

}  // namespace

SolverReport solve_with_nlopt_slsqp(Problem& problem, const SolverOptions& options, const IterationObserver& observer) {
  std::string error;
  const NloptSlsqpOptions so = NloptSlsqpOptions::FromSolverOptions(options, &error);
  if (error.empty()) so.IsValid(&error);
  if (!error.empty()) return refused(problem, "invalid options: " + error);
  const int n = problem.num_variables();
  if (n > kSlsqpMaxVariables) {
    // SLSQP keeps a dense n x n quasi-Newton matrix and solves dense least-squares subproblems:
    // O(n^2) memory, O(n^3) time per iteration. Refuse before anything of that size exists.
    // (Even below the limit an iteration is slow: measured here, one SLSQP iteration took about
    // 10 CPU-seconds at 1200 variables and 2 CPU-minutes at 1998. NLopt checks maxtime only
    // between evaluations, so a single iteration can overrun time_limit_s.)
    return refused(problem, "NLopt LD_SLSQP refused: " + std::to_string(n) + " variables is more than its limit of " +
                                std::to_string(kSlsqpMaxVariables) +
                                " (dense SQP: O(n^2) memory and O(n^3) work per iteration)");
  }
  if (!(options.time_limit_s > 0)) return out_of_time(problem, "LD_SLSQP");
  return guarded(problem, "LD_SLSQP", [&](SolverReport& report, const Stopwatch& clock) {
    const Solved solved(problem, so.scaled);
    StopTests tests;
    tests.stationarity = so.stationarity_stop && equality_only(problem);
    tests.tolerance = so.stationarity_tolerance > 0 ? so.stationarity_tolerance : options.tolerance;
    if (tests.stationarity) tests.ftol_rel = so.ftol_rel, tests.xtol_rel = so.xtol_rel;
    Evaluator ev(*solved.problem, problem, solved.scaled.get(), options.constraint_tolerance,
                 IterateKind::WithGradient, tests, observer, report, clock);
    std::vector<ConstraintBlock> eq, ineq;
    ev.build_blocks(std::max(1, ev.m()), eq, ineq);  // one vector-valued constraint of each kind

    nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
    opt.set_min_objective(objective_cb, &ev);
    add_blocks(opt, eq, true);
    add_blocks(opt, ineq, false);
    set_bounds(*solved.problem, opt);
    // NLopt's own ftol / xtol would fire at infeasible iterates too (NLopt 2.7.1 slsqp.c): on the
    // problems where the adapter can judge optimality (equalities only) the Evaluator applies them,
    // at feasible iterates only; with inequality rows or bounds NLopt keeps them.
    opt.set_ftol_rel(tests.stationarity ? 0.0 : so.ftol_rel);
    opt.set_xtol_rel(tests.stationarity ? 0.0 : so.xtol_rel);
    opt.set_maxeval(evaluation_budget(options.max_iterations));  // objective evaluations, see above
    opt.set_maxtime(options.time_limit_s);
    ev.set_time_limit(options.time_limit_s);

    std::vector<double> x = solved.start();
    run(opt, "LD_SLSQP", "iterate", ev, x, report);
    solved.to_caller(x);
    report.x = std::move(x);
    if (solved.scaled) report.message += "; solved in the problem's unit-free scales";
    finish(report, ev, clock);
  });
}

SolverReport solve_with_nlopt_auglag(Problem& problem, const SolverOptions& options, const IterationObserver& observer) {
  std::string error;
  const NloptAuglagOptions ao = NloptAuglagOptions::FromSolverOptions(options, &error);
  if (error.empty()) ao.IsValid(&error);
  if (!error.empty()) return refused(problem, "invalid options: " + error);
  const int n = problem.num_variables();
  if (!(options.time_limit_s > 0)) return out_of_time(problem, "AUGLAG");
  return guarded(problem, "AUGLAG", [&](SolverReport& report, const Stopwatch& clock) {
    const Solved solved(problem, ao.scaled);
    StopTests tests;
    tests.stationarity = ao.stationarity_stop && equality_only(problem);
    tests.tolerance = ao.stationarity_tolerance > 0 ? ao.stationarity_tolerance : options.tolerance;
    // The outer ftol / xtol are AUGLAG's own (it applies them at feasible outer iterates only).
    Evaluator ev(*solved.problem, problem, solved.scaled.get(), options.constraint_tolerance,
                 IterateKind::WithoutGradient, tests, observer, report, clock);
    std::vector<ConstraintBlock> eq, ineq;
    const long rows = std::max(1L, kMaxAuglagBlockDoubles / std::max(1, n));
    ev.build_blocks(static_cast<int>(std::min<long>(rows, INT_MAX)), eq, ineq);

    // AUGLAG_EQ puts only the equalities into the augmented Lagrangian and hands inequalities to
    // the inner optimizer, which the unconstrained ones cannot take; with inequality rows use AUGLAG
    // (both in).
    const auto algorithm = ineq.empty() ? nlopt::AUGLAG_EQ : nlopt::AUGLAG;
    const int budget = evaluation_budget(options.max_iterations);

    // NLopt sets no stopping criterion by default, for the inner optimizer either: without these
    // every subproblem would run until the outer budget is spent.
    nlopt::opt local(nlopt_algorithm(ao.inner), static_cast<unsigned>(n));
    local.set_ftol_rel(ao.inner_ftol_rel);
    local.set_xtol_rel(ao.inner_xtol_rel);
    // One subproblem may use half the budget, so there is always room for more than one
    // multiplier update (AUGLAG additionally caps each subproblem at what is left of the total).
    local.set_maxeval(std::max(1, budget / 2));
    // A time limit of its own: AUGLAG hands each subproblem what is left of its time, and a negative
    // remainder reads as "no limit" to nlopt_optimize_limited; NLopt's TNEWTON codes (luksan) ignore
    // the force-stop flag, so without this a subproblem could outlive the stage's budget.
    local.set_maxtime(options.time_limit_s);
    const int storage = ao.inner_vector_storage > 0 ? ao.inner_vector_storage : options.lbfgs_history;
    if (storage > 0) local.set_vector_storage(static_cast<unsigned>(storage));

    nlopt::opt opt(algorithm, static_cast<unsigned>(n));
    opt.set_local_optimizer(local);  // copies `local`, so it is configured first
    opt.set_min_objective(objective_cb, &ev);
    add_blocks(opt, eq, true);
    add_blocks(opt, ineq, false);
    set_bounds(*solved.problem, opt);
    opt.set_ftol_rel(ao.ftol_rel);
    opt.set_xtol_rel(ao.xtol_rel);
    opt.set_maxeval(budget);  // all objective evaluations, inner ones included
    opt.set_maxtime(options.time_limit_s);
    ev.set_time_limit(options.time_limit_s);

    std::vector<double> x = solved.start();
    const std::string name = std::string(ineq.empty() ? "AUGLAG_EQ" : "AUGLAG") + " + " + to_string(ao.inner);
    run(opt, name.c_str(), "outer iterate", ev, x, report);
    solved.to_caller(x);
    report.x = std::move(x);
    if (solved.scaled) report.message += "; solved in the problem's unit-free scales";
    finish(report, ev, clock);
  });
}

}  // namespace iss
