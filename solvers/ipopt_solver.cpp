// Ipopt 3.11 back-end: a TNLP adapter that forwards every query to an iss::Problem.
//
// What the adapter adds on top of plain forwarding:
//   - a wall-clock time limit (Ipopt 3.11 only knows CPU time), checked once per iteration in
//     intermediate_callback; hitting it stops Ipopt as a user stop, which we report as TimeLimit;
//   - the iteration history, from intermediate_callback (3.11 has no access to the current iterate
//     there, so a record holds Ipopt's own objective and primal infeasibility);
//   - options.extra passed through as Ipopt options, typed by Ipopt's own option registry, so an
//     unknown name or an unparsable value is a Failure before any iteration is run;
//   - no exception ever leaves solve_with_ipopt: an exception from the problem is recorded, let
//     through Ipopt (which stops on it) and reported as a Failure carrying its text.
#include "iss/solvers/ipopt_solver.hpp"

#include "iss/solvers/option_reader.hpp"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace iss {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// Ipopt treats any bound at or beyond +-1e19 (its nlp_*_bound_inf defaults) as absent.
constexpr double kIpoptInfinity = 2e19;

double to_ipopt_bound(double v) {
  if (std::isnan(v)) return v;  // let Ipopt reject it as an invalid problem definition
  if (v >= kIpoptInfinity) return kIpoptInfinity;
  if (v <= -kIpoptInfinity) return -kIpoptInfinity;
  return v;
}

std::string status_text(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Optimal Solution Found.";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved To Acceptable Level.";
    case Ipopt::Infeasible_Problem_Detected: return "Converged to a point of local infeasibility. Problem may be infeasible.";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search Direction is becoming Too Small.";
    case Ipopt::Diverging_Iterates: return "Iterates diverging; problem might be unbounded.";
    case Ipopt::User_Requested_Stop: return "Stopping optimization at current point as requested by user.";
    case Ipopt::Feasible_Point_Found: return "Feasible point for square problem found.";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum Number of Iterations Exceeded.";
    case Ipopt::Restoration_Failed: return "Restoration Failed!";
    case Ipopt::Error_In_Step_Computation: return "Error in step computation (regularization becomes too large?)!";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum CPU time exceeded.";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Problem has too few degrees of freedom.";
    case Ipopt::Invalid_Problem_Definition: return "Problem has inconsistent variable bounds or constraint sides.";
    case Ipopt::Invalid_Option: return "Invalid option encountered.";
    case Ipopt::Invalid_Number_Detected: return "Invalid number in NLP function or derivative detected.";
    case Ipopt::Unrecoverable_Exception: return "Some uncaught Ipopt exception encountered.";
    case Ipopt::NonIpopt_Exception_Thrown: return "Unknown Exception caught in Ipopt.";
    case Ipopt::Insufficient_Memory: return "Not enough memory.";
    case Ipopt::Internal_Error: return "Internal error in Ipopt.";
  }
  return "Unknown Ipopt return status " + std::to_string(static_cast<int>(s)) + ".";
}

SolverExit map_status(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level: return SolverExit::Success;
    case Ipopt::Maximum_Iterations_Exceeded: return SolverExit::IterationLimit;
    case Ipopt::Maximum_CpuTime_Exceeded: return SolverExit::TimeLimit;
    case Ipopt::Infeasible_Problem_Detected: return SolverExit::Infeasible;
    case Ipopt::Diverging_Iterates: return SolverExit::Diverged;
    default: return SolverExit::Failure;
  }
}

std::string describe_current_exception() {
  try {
    throw;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

class Adapter final : public Ipopt::TNLP {
 public:
  Adapter(Problem& p, const SolverOptions& o, const IterationObserver& obs, bool exact, const Stopwatch& clock,
          SolverReport& report)
      : p_(p), o_(o), obs_(obs), exact_(exact), clock_(clock), report_(report) {}

  bool time_limit_hit() const { return time_limit_hit_; }
  bool finalized() const { return finalized_; }
  const std::string& error() const { return error_; }  // first problem/observer exception, if any

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = p_.num_variables();
    m = p_.num_constraints();
    nnz_jac_g = static_cast<Index>(p_.jacobian_structure().size());
    nnz_h_lag = exact_ ? static_cast<Index>(p_.hessian_structure().size()) : 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    return guarded([&] {
      p_.variable_bounds(std::span<double>(x_l, n), std::span<double>(x_u, n));
      p_.constraint_bounds(std::span<double>(g_l, m), std::span<double>(g_u, m));
      for (Index i = 0; i < n; ++i) x_l[i] = to_ipopt_bound(x_l[i]), x_u[i] = to_ipopt_bound(x_u[i]);
      for (Index k = 0; k < m; ++k) g_l[k] = to_ipopt_bound(g_l[k]), g_u[k] = to_ipopt_bound(g_u[k]);
    });
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index, bool init_lambda,
                          Number*) override {
    if (init_z || init_lambda) {
      // Only reachable through warm_start_init_point in options.extra; we hold no multipliers.
      note_error("Ipopt asked for starting multipliers (warm start), which this back-end does not provide");
      return false;
    }
    if (!init_x) return true;
    return guarded([&] { p_.start_point(std::span<double>(x, n)); });
  }

  // Asked only under nlp_scaling_method = user-scaling (set when the problem suggests scales).
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                              bool& use_g_scaling, Index m, Number* g_scaling) override {
    return guarded([&] {
      double so = 1.0;
      std::vector<double> sx, sc;
      use_x_scaling = use_g_scaling = ScaledProblem::suggested(p_, so, sx, sc);
      obj_scaling = so;
      for (Index i = 0; i < n; ++i) x_scaling[i] = sx[i];
      for (Index k = 0; k < m; ++k) g_scaling[k] = sc[k];
    });
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    return guarded([&] { obj_value = p_.energy(std::span<const double>(x, n)); });
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    return guarded([&] { p_.gradient(std::span<const double>(x, n), std::span<double>(grad_f, n)); });
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    return guarded([&] { p_.constraints(std::span<const double>(x, n), std::span<double>(g, m)); });
  }

  bool eval_jac_g(Index n, const Number* x, bool, Index, Index nele_jac, Index* iRow, Index* jCol,
                  Number* values) override {
    return guarded([&] {
      if (values == nullptr) {
        const auto& s = p_.jacobian_structure();
        for (Index k = 0; k < nele_jac; ++k) iRow[k] = s[k].row, jCol[k] = s[k].col;
      } else {
        p_.jacobian_values(std::span<const double>(x, n), std::span<double>(values, nele_jac));
      }
    });
  }

  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index m, const Number* lambda, bool,
              Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    if (!exact_) return false;  // not called in limited-memory mode
    return guarded([&] {
      if (values == nullptr) {
        const auto& s = p_.hessian_structure();
        for (Index k = 0; k < nele_hess; ++k) iRow[k] = s[k].row, jCol[k] = s[k].col;
      } else {
        p_.hessian_values(std::span<const double>(x, n), obj_factor, std::span<const double>(lambda, m),
                          std::span<double>(values, nele_hess));
      }
    });
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    if (x != nullptr) {
      report_.x.assign(x, x + n);
      finalized_ = true;
    }
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number obj_value, Number inf_pr, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    const double t = clock_.seconds();
    const IterationRecord rec{iter, obj_value, inf_pr, t, 0};
    report_.history.push_back(rec);
    last_iteration_ = iter;
    if (obs_) {
      try {
        obs_(rec);
      } catch (...) {
        note_error("iteration observer threw: " + describe_current_exception());
        return false;
      }
    }
    if (t > o_.time_limit_s) {
      time_limit_hit_ = true;
      return false;
    }
    return true;
  }

  int last_iteration() const { return last_iteration_; }

 private:
  // Runs one forwarded query. An exception is recorded and re-thrown: Ipopt does not catch foreign
  // exceptions inside its algorithm, so the solve ends at once (NonIpopt_Exception_Thrown) and we
  // report the recorded text.
  template <class F>
  bool guarded(F&& f) {
    try {
      f();
      return true;
    } catch (...) {
      note_error("exception in problem evaluation: " + describe_current_exception());
      throw;
    }
  }
  void note_error(const std::string& what) {
    if (error_.empty()) error_ = what;
  }

  Problem& p_;
  const SolverOptions& o_;
  const IterationObserver& obs_;
  bool exact_;
  const Stopwatch& clock_;
  SolverReport& report_;
  bool time_limit_hit_ = false;
  bool finalized_ = false;
  int last_iteration_ = 0;
  std::string error_;
};

// Checks a sparsity pattern against the problem's dimensions; returns a message, empty if fine.
std::string check_structure(const std::vector<SparsityEntry>& s, int rows, int cols, const char* what,
                            bool lower_triangle) {
  for (size_t k = 0; k < s.size(); ++k) {
    const auto [r, c] = s[k];
    if (r < 0 || r >= rows || c < 0 || c >= cols || (lower_triangle && r < c)) {
      std::ostringstream out;
      out << what << " entry " << k << " = (" << r << ", " << c << ") is "
          << (lower_triangle && r < c && r >= 0 && c < cols ? "above the diagonal" : "out of range") << " for a "
          << rows << " x " << cols << " matrix";
      return out.str();
    }
  }
  return {};
}

bool parse_number(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size();
}

bool parse_integer(const std::string& text, Ipopt::Index& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (errno != 0 || end != text.c_str() + text.size()) return false;
  if (v < std::numeric_limits<Ipopt::Index>::min() || v > std::numeric_limits<Ipopt::Index>::max()) return false;
  out = static_cast<Ipopt::Index>(v);
  return true;
}

// Sets one options.extra entry, its type taken from Ipopt's registry. Returns a message on failure.
std::string set_extra_option(Ipopt::IpoptApplication& app, const std::string& name, const std::string& value) {
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> opt = app.RegOptions()->GetOption(name);
  if (Ipopt::IsNull(opt)) return "unknown Ipopt option '" + name + "'";
  bool ok = false;
  switch (opt->Type()) {
    case Ipopt::OT_Number: {
      double v = 0;
      if (!parse_number(value, v)) return "Ipopt option '" + name + "' takes a number, not '" + value + "'";
      ok = app.Options()->SetNumericValue(name, v);
      break;
    }
    case Ipopt::OT_Integer: {
      Ipopt::Index v = 0;
      if (!parse_integer(value, v)) return "Ipopt option '" + name + "' takes an integer, not '" + value + "'";
      ok = app.Options()->SetIntegerValue(name, v);
      break;
    }
    case Ipopt::OT_String: ok = app.Options()->SetStringValue(name, value); break;
    default: return "Ipopt option '" + name + "' has a type this back-end cannot set";
  }
  if (!ok) return "Ipopt rejected the value '" + value + "' for option '" + name + "'";
  return {};
}

}  // namespace

// The tuned defaults (studies/tuning.json, results/tuning/selection.md): with the exact Hessian the
// problem's scales and the adaptive barrier update; limited-memory with Ipopt's own gradient-based
// scaling (the paper's set-up), Ipopt's 6 updates and the scalar2 initial matrix.
IpoptOptions IpoptOptions::Defaults(bool exact_hessian) {
  IpoptOptions o;
  if (exact_hessian) {
    o.scaling = IpoptScaling::Problem;
    o.mu_strategy = IpoptMuStrategy::Adaptive;
  } else {
    o.scaling = IpoptScaling::GradientBased;
    o.limited_memory_initialization = IpoptLimitedMemoryInitialization::Scalar2;
  }
  return o;
}

IpoptOptions IpoptOptions::FromSolverOptions(const SolverOptions& options, bool exact_hessian, std::string* error) {
  IpoptOptions o = Defaults(exact_hessian);
  OptionReader r(options.extra, exact_hessian ? "ipopt-exact" : "ipopt-lbfgs");
  r.choice("nlp_scaling_method", o.scaling,
           {{"gradient-based", IpoptScaling::GradientBased},
            {"user-scaling", IpoptScaling::Problem},
            {"none", IpoptScaling::None}});
  r.choice("mu_strategy", o.mu_strategy, {{"monotone", IpoptMuStrategy::Monotone}, {"adaptive", IpoptMuStrategy::Adaptive}});
  if (!exact_hessian) {
    r.integer("limited_memory_max_history", o.limited_memory_max_history, 1, 10000);
    r.choice("limited_memory_initialization", o.limited_memory_initialization,
             {{"scalar1", IpoptLimitedMemoryInitialization::Scalar1},
              {"scalar2", IpoptLimitedMemoryInitialization::Scalar2},
              {"constant", IpoptLimitedMemoryInitialization::Constant}});
  }
  // Everything else goes to Ipopt, whose registry types and checks it (solve_with_ipopt).
  for (const auto& [key, value] : options.extra)
    if (!r.has_been_read(key)) {
      o.passthrough[key] = value;
      r.mark_read(key);
    }
  if (error) *error = r.errors();
  return o;
}

bool IpoptOptions::IsValid(std::string* error) const {
  if (limited_memory_max_history < 1) {
    if (error) *error = "limited_memory_max_history must be >= 1";
    return false;
  }
  return true;
}

SolverReport solve_with_ipopt(Problem& problem, const SolverOptions& options, const IterationObserver& observer,
                              bool exact_hessian) {
  const Stopwatch clock;
  SolverReport report;
  auto finish = [&](SolverExit exit, std::string message) {
    report.exit = exit;
    report.message = std::move(message);
    report.wall_time_s = clock.seconds();
    return report;
  };

  try {
    const int n = problem.num_variables();
    const int m = problem.num_constraints();
    report.x.assign(static_cast<size_t>(std::max(n, 0)), 0.0);
    problem.start_point(report.x);
    std::string option_error;
    const IpoptOptions io = IpoptOptions::FromSolverOptions(options, exact_hessian, &option_error);
    if (option_error.empty()) io.IsValid(&option_error);
    if (!option_error.empty()) return finish(SolverExit::Refused, "invalid options: " + option_error);

    if (exact_hessian && !problem.has_hessian())
      return finish(SolverExit::Refused, "exact-Hessian Ipopt needs a problem with a Hessian; this one has none");
    if (std::string e = check_structure(problem.jacobian_structure(), m, n, "Jacobian structure", false); !e.empty())
      return finish(SolverExit::Failure, e);
    if (exact_hessian) {
      if (std::string e = check_structure(problem.hessian_structure(), n, n, "Hessian structure", true); !e.empty())
        return finish(SolverExit::Failure, e);
    }

    // No console journal unless verbose: then nothing Ipopt says (including its complaints about
    // options, which we report ourselves) reaches stdout in the quiet mode.
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(options.verbose);
    auto opts = app->Options();
    std::string rejected;  // Ipopt refuses out-of-range values (tol <= 0, max_iter < 0, ...)
    auto num = [&](const char* name, double v) {
      if (!opts->SetNumericValue(name, v) && rejected.empty()) rejected = name + (" = " + std::to_string(v));
    };
    auto integer = [&](const char* name, int v) {
      if (!opts->SetIntegerValue(name, v) && rejected.empty()) rejected = name + (" = " + std::to_string(v));
    };
    auto str = [&](const char* name, const char* v) {
      if (!opts->SetStringValue(name, v) && rejected.empty()) rejected = name + (" = " + std::string(v));
    };
    num("tol", options.tolerance);
    num("constr_viol_tol", options.constraint_tolerance);
    integer("max_iter", options.max_iterations);
    str("linear_solver", "mumps");
    integer("print_level", options.verbose ? 5 : 0);
    str("sb", "yes");
    str("hessian_approximation", exact_hessian ? "exact" : "limited-memory");
    if (!exact_hessian) {
      integer("limited_memory_max_history",
              options.lbfgs_history > 0 ? options.lbfgs_history : io.limited_memory_max_history);
      str("limited_memory_initialization",
          io.limited_memory_initialization == IpoptLimitedMemoryInitialization::Scalar2    ? "scalar2"
          : io.limited_memory_initialization == IpoptLimitedMemoryInitialization::Constant ? "constant"
                                                                                           : "scalar1");
    }
    str("mu_strategy", io.mu_strategy == IpoptMuStrategy::Adaptive ? "adaptive" : "monotone");
    // The problem's unit-free scales (Problem::scaling) instead of Ipopt's gradient-based ones, which
    // depend on the units a scene is written in (measured with the exact Hessian on the case study:
    // 19/68/26 iterations in metres, 25/83/42 in millimetres; with them 15/51/35 in both, and fewer
    // on six of the seven interlaced stages). Which one each back-end uses by default is tuned
    // (IpoptOptions::Defaults, docs/peers.md).
    const char* scaling = "gradient-based";
    if (io.scaling == IpoptScaling::None) scaling = "none";
    if (io.scaling == IpoptScaling::Problem) {
      double so = 1.0;
      std::vector<double> sx, sc;
      if (ScaledProblem::suggested(problem, so, sx, sc)) scaling = "user-scaling";
    }
    str("nlp_scaling_method", scaling);
    if (!rejected.empty()) return finish(SolverExit::Failure, "Ipopt rejected the setting " + rejected);
    for (const auto& [name, value] : io.passthrough) {
      // The Hessian mode is the back-end's identity (ipopt-exact / ipopt-lbfgs), and the adapter
      // only offers Hessian structure in exact mode.
      if (name == "hessian_approximation")
        return finish(SolverExit::Refused,
                      "option 'hessian_approximation' is fixed by the back-end choice (ipopt-exact or ipopt-lbfgs)");
      if (std::string e = set_extra_option(*app, name, value); !e.empty())
        return finish(SolverExit::Refused, "invalid options: " + e);
    }

    // "" skips reading an ipopt.opt from the working directory: only our options count.
    Ipopt::ApplicationReturnStatus status = app->Initialize("");
    if (status != Ipopt::Solve_Succeeded)
      return finish(SolverExit::Failure, "Ipopt initialisation failed: " + status_text(status));

    Ipopt::SmartPtr<Adapter> adapter = new Adapter(problem, options, observer, exact_hessian, clock, report);
    try {
      status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(adapter)));
    } catch (...) {
      // Ipopt catches what it can itself; this is only a safety net.
      return finish(SolverExit::Failure, "exception out of Ipopt: " + describe_current_exception());
    }

    const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics();
    report.iterations = Ipopt::IsValid(stats) ? stats->IterationCount() : adapter->last_iteration();

    if (!adapter->error().empty()) return finish(SolverExit::Failure, adapter->error());
    // We stop Ipopt only for the time limit; whatever Ipopt then calls its status, that is why it stopped.
    if (adapter->time_limit_hit() && map_status(status) != SolverExit::Success) {
      std::ostringstream out;
      out << "Stopped: wall-clock time limit of " << options.time_limit_s << " s reached.";
      return finish(SolverExit::TimeLimit, out.str());
    }
    return finish(map_status(status), status_text(status));
  } catch (...) {
    return finish(SolverExit::Failure, "exception in the Ipopt back-end: " + describe_current_exception());
  }
}

}  // namespace iss
