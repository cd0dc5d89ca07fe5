#pragma once
// The solver-agnostic nonlinear program every back-end sees:
//   minimise f(x) subject to  lo <= x <= hi,  cl <= c(x) <= cu,
// with a sparse constraint Jacobian of fixed structure and, optionally, a sparse Hessian of the
// Lagrangian  obj_factor * grad^2 f + sum_k lambda_k grad^2 c_k  (lower triangle).
// A back-end may call the evaluations in any order at any point.
#include <any>
#include <chrono>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "iss/enum_words.hpp"

namespace iss {

struct SparsityEntry {
  int row, col;
};

class Problem {
 public:
  virtual ~Problem() = default;
  virtual int num_variables() const = 0;
  virtual int num_constraints() const = 0;
  virtual void start_point(std::span<double> x) const = 0;
  // Defaults: no variable bounds, every constraint an equality c(x) = 0.
  virtual void variable_bounds(std::span<double> lo, std::span<double> hi) const;
  virtual void constraint_bounds(std::span<double> cl, std::span<double> cu) const;

  virtual double energy(std::span<const double> x) = 0;
  virtual void gradient(std::span<const double> x, std::span<double> g) = 0;
  virtual void constraints(std::span<const double> x, std::span<double> c) = 0;
  virtual const std::vector<SparsityEntry>& jacobian_structure() const = 0;
  virtual void jacobian_values(std::span<const double> x, std::span<double> values) = 0;

  virtual bool has_hessian() const { return false; }
  virtual const std::vector<SparsityEntry>& hessian_structure() const;  // lower triangle, row >= col
  virtual void hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                              std::span<double> values);

  // Optional scale factors (Ipopt's convention): a back-end may solve the equivalent problem in
  // f~ = objective * f, x~_i = variables[i] * x_i, c~_k = constraints[k] * c_k, whose numbers are
  // free of the units the problem happens to be written in. False (the default) suggests none.
  virtual bool scaling(double& objective, std::span<double> variables, std::span<double> constraints) const {
    (void)objective, (void)variables, (void)constraints;
    return false;
  }

  // Optional, for rounding estimates (the verdict's floor, docs/verdict.md): for every gradient
  // component, the sum of the absolute values of the terms it is summed from (per energy stencil).
  // False (the default) when the problem does not offer it.
  virtual bool gradient_term_magnitudes(std::span<const double> x, std::span<double> magnitudes) {
    (void)x, (void)magnitudes;
    return false;
  }

  // Optional, for rounding estimates: the absolute rounding each variable carries when the point is
  // stored the way result files store it (vertex positions and directors in double precision).
  // False (the default) when the problem does not offer it.
  virtual bool representation_rounding(std::span<const double> x, std::span<double> rounding) {
    (void)x, (void)rounding;
    return false;
  }

  // Optional least-squares form of the energy, f(x) = 1/2 |r(x)|^2, for Gauss-Newton back-ends
  // (Ceres). num_energy_residuals() == 0 means the problem does not offer it.
  virtual int num_energy_residuals() const { return 0; }
  virtual void energy_residuals(std::span<const double> x, std::span<double> r);
  virtual const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const;
  virtual void energy_residual_jacobian_values(std::span<const double> x, std::span<double> values);
};

struct EvaluationCounts {
  long energy = 0, gradient = 0, constraints = 0, jacobian = 0, hessian = 0;
  long total() const { return energy + gradient + constraints + jacobian + hessian; }
};

// Wraps a problem and counts every evaluation; back-ends are handed this, so counts are comparable.
class CountingProblem final : public Problem {
 public:
  explicit CountingProblem(Problem& inner) : p_(inner) {}
  int num_variables() const override { return p_.num_variables(); }
  int num_constraints() const override { return p_.num_constraints(); }
  void start_point(std::span<double> x) const override { p_.start_point(x); }
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override { p_.variable_bounds(lo, hi); }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override { p_.constraint_bounds(cl, cu); }
  double energy(std::span<const double> x) override { ++n_.energy; return p_.energy(x); }
  void gradient(std::span<const double> x, std::span<double> g) override { ++n_.gradient; p_.gradient(x, g); }
  void constraints(std::span<const double> x, std::span<double> c) override { ++n_.constraints; p_.constraints(x, c); }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return p_.jacobian_structure(); }
  void jacobian_values(std::span<const double> x, std::span<double> v) override { ++n_.jacobian; p_.jacobian_values(x, v); }
  bool has_hessian() const override { return p_.has_hessian(); }
  bool scaling(double& o, std::span<double> v, std::span<double> c) const override { return p_.scaling(o, v, c); }
  bool gradient_term_magnitudes(std::span<const double> x, std::span<double> t) override {
    return p_.gradient_term_magnitudes(x, t);
  }
  bool representation_rounding(std::span<const double> x, std::span<double> r) override {
    return p_.representation_rounding(x, r);
  }
  const std::vector<SparsityEntry>& hessian_structure() const override { return p_.hessian_structure(); }
  void hessian_values(std::span<const double> x, double of, std::span<const double> l, std::span<double> v) override {
    ++n_.hessian;
    p_.hessian_values(x, of, l, v);
  }
  // Residual evaluations count as energy evaluations, their Jacobians as gradients.
  int num_energy_residuals() const override { return p_.num_energy_residuals(); }
  void energy_residuals(std::span<const double> x, std::span<double> r) override { ++n_.energy; p_.energy_residuals(x, r); }
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override {
    return p_.energy_residual_jacobian_structure();
  }
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> v) override {
    ++n_.gradient;
    p_.energy_residual_jacobian_values(x, v);
  }
  const EvaluationCounts& counts() const { return n_; }

 private:
  Problem& p_;
  EvaluationCounts n_;
};

// The same problem in scaled numbers: f~(x~) = so f(x~ / sx), c~(x~) = sc . c(x~ / sx), with every
// derivative transformed to match (Hessian of the Lagrangian included), so a back-end can work in
// unit-free numbers and map its answer back with unscale(). Scales must be positive and finite.
class ScaledProblem final : public Problem {
 public:
  ScaledProblem(Problem& inner, double objective_scale, std::vector<double> variable_scales,
                std::vector<double> constraint_scales);
  // The inner problem's own suggestion (Problem::scaling); false when it suggests none (all scales 1).
  static bool suggested(const Problem& inner, double& objective_scale, std::vector<double>& variable_scales,
                        std::vector<double>& constraint_scales);
  // The inner problem in its suggested scales, or null when it suggests none.
  static std::unique_ptr<ScaledProblem> from_suggestion(Problem& inner);

  int num_variables() const override { return p_.num_variables(); }
  int num_constraints() const override { return p_.num_constraints(); }
  void start_point(std::span<double> x) const override;
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override;
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override;
  double energy(std::span<const double> x) override;
  void gradient(std::span<const double> x, std::span<double> g) override;
  void constraints(std::span<const double> x, std::span<double> c) override;
  const std::vector<SparsityEntry>& jacobian_structure() const override { return p_.jacobian_structure(); }
  void jacobian_values(std::span<const double> x, std::span<double> values) override;
  bool has_hessian() const override { return p_.has_hessian(); }
  const std::vector<SparsityEntry>& hessian_structure() const override { return p_.hessian_structure(); }
  void hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                      std::span<double> values) override;
  bool gradient_term_magnitudes(std::span<const double> x, std::span<double> t) override;
  bool representation_rounding(std::span<const double> x, std::span<double> r) override;
  int num_energy_residuals() const override { return p_.num_energy_residuals(); }
  void energy_residuals(std::span<const double> x, std::span<double> r) override;
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override {
    return p_.energy_residual_jacobian_structure();
  }
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) override;

  // x = x~ / sx, in place.
  void unscale(std::span<double> x) const;
  double objective_scale() const { return so_; }
  const std::vector<double>& variable_scales() const { return sx_; }
  const std::vector<double>& constraint_scales() const { return sc_; }

 private:
  std::span<const double> inner_x(std::span<const double> x);
  Problem& p_;
  double so_;
  std::vector<double> sx_, sc_, x_, lam_;
};

// ---- What every back-end takes and returns ------------------------------------------------------

struct IterationRecord {
  int iteration = 0;
  double energy = 0;
  double max_violation = 0;
  double time_s = 0;
  long evaluations = 0;  // cumulative, all kinds
  // The back-end's own stationarity measure at this iterate when it has one (NaN otherwise); the
  // workbench's verdict is computed separately, on the returned point only.
  double kkt_residual = std::numeric_limits<double>::quiet_NaN();
};
using IterationObserver = std::function<void(const IterationRecord&)>;

struct SolverOptions {
  double tolerance = 1e-10;             // the back-end's own optimality tolerance
  double constraint_tolerance = 1e-10;  // the back-end's own feasibility tolerance
  int max_iterations = 3000;
  double time_limit_s = 120.0;
  int lbfgs_history = 0;  // limited-memory history; 0: the back-end's own (tuned) default
  bool verbose = false;
  // Threads a back-end may use inside one solve (newton: its supernodal KKT factorisation); its
  // result must not depend on them. The pipeline hands its own threads to a stage solved as one
  // problem, and 1 to each of several solved side by side.
  int threads = 1;
  std::map<std::string, std::string> extra;  // back-end specific, by name
};

// How a back-end says it stopped. The workbench's status (verdict.hpp) is computed separately.
enum class SolverExit { Success, IterationLimit, TimeLimit, Infeasible, Diverged, Failure, Refused };
template <>
struct EnumWords<SolverExit> {
  static constexpr const char* what = "solver exit";
  static constexpr std::array<std::pair<SolverExit, const char*>, 7> words{{
      {SolverExit::Success, "success"},
      {SolverExit::IterationLimit, "max_iterations"},
      {SolverExit::TimeLimit, "time_limit"},
      {SolverExit::Infeasible, "infeasible"},
      {SolverExit::Diverged, "diverged"},
      {SolverExit::Failure, "failed"},
      {SolverExit::Refused, "refused"},
  }};
};

struct SolverReport {
  std::vector<double> x;  // the returned point (always the back-end's final iterate)
  SolverExit exit = SolverExit::Failure;
  std::string message;    // the solver's own words
  int iterations = 0;
  EvaluationCounts evaluations;
  double wall_time_s = 0;
  std::vector<IterationRecord> history;
  // The back-end's own details, typed per back-end (e.g. NewtonDetails, newton_solver.hpp): read with
  // std::any_cast. Empty when the back-end offers none.
  std::any details;
};

// A back-end: solves `problem` from its start point. Must return a report even when it fails.
using SolveFunction = std::function<SolverReport(Problem& problem, const SolverOptions& options,
                                                 const IterationObserver& observer)>;

// Monotonic stopwatch shared by back-ends for histories and time limits.
class Stopwatch {
 public:
  Stopwatch() : t0_(std::chrono::steady_clock::now()) {}
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(); }

 private:
  std::chrono::steady_clock::time_point t0_;
};

// Adds its own lifetime, in seconds, to a time account (newton's and the KKT system's splits).
class ScopedTime {
 public:
  explicit ScopedTime(double& account) : account_(account) {}
  ~ScopedTime() { account_ += clock_.seconds(); }
  ScopedTime(const ScopedTime&) = delete;
  ScopedTime& operator=(const ScopedTime&) = delete;

 private:
  double& account_;
  Stopwatch clock_;
};

// Largest violation of cl <= c <= cu.
double max_violation(std::span<const double> c, std::span<const double> cl, std::span<const double> cu);

}  // namespace iss
