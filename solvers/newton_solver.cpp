// Line-search SQP with the exact Hessian for equality-constrained problems: see newton_solver.hpp.
//
// Notation: L(x, l) = f(x) + l^T (c(x) - cl), g = grad f, A = the Jacobian of c, H = the Hessian of
// L (from Problem::hessian_values with obj_factor 1). The Newton step (dx, dl) solves
//     [ H + dw I   A^T  ] [dx]     [ g + A^T l ]
//     [ A         -dc I ] [dl] = - [ c - cl    ]
// and the iterate moves to (x + a dx, l + a dl).
#include "iss/solvers/newton_solver.hpp"

#include "iss/kkt_system.hpp"

#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace iss {
namespace {

using Vec = Eigen::VectorXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

double inf_norm(const Vec& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }
double one_norm(const Vec& v) { return v.size() ? v.lpNorm<1>() : 0.0; }
bool all_finite(const Vec& v) { return v.allFinite(); }
std::span<const double> cspan(const Vec& v) { return {v.data(), static_cast<size_t>(v.size())}; }
std::span<double> mspan(Vec& v) { return {v.data(), static_cast<size_t>(v.size())}; }

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2e", v);
  return buf;
}

class NewtonRun {
 public:
  NewtonRun(Problem& p, const SolverOptions& o, const NewtonOptions& no, const IterationObserver& obs,
            const Stopwatch& clock, SolverReport& rep, Vec cl)
      : p_(p), o_(o), no_(no), obs_(obs), clock_(clock), rep_(rep), n_(p.num_variables()), m_(p.num_constraints()),
        hs_(p.hessian_structure()), js_(p.jacobian_structure()), cl_(std::move(cl)),
        kkt_(n_, m_, hs_, js_, KktSystem::kDenseRowEntries, no.factorisation), setup_s_(0) {
    kkt_.set_threads(o.threads);
    setup_s_ = clock.seconds();
  }

  void run();
  // The problem is a ScaledProblem: histories report energy / objective_scale and the violation of
  // c / constraint_scales, in the units of the problem the caller handed in.
  // The stopping tests (and the rounding floor) are those of the caller's units too, the ones the
  // workbench's verdict uses: only the steps are computed in the scaled numbers.
  void report_unscaled(const ScaledProblem& sp) {
    f_unit_ = 1.0 / sp.objective_scale();
    c_unit_ = Eigen::Map<const Vec>(sp.constraint_scales().data(), m_).cwiseInverse();
    x_scale_ = Eigen::Map<const Vec>(sp.variable_scales().data(), n_);
    g_unit_ = x_scale_ * f_unit_;
  }

 private:
  // Objective and shifted constraints c - cl at x; false when either is not finite.
  bool eval_fc(const Vec& x, double& f, Vec& c) {
    const ScopedTime timed(fc_s_);
    f = p_.energy(cspan(x));
    c.resize(m_);
    if (m_ > 0) {
      p_.constraints(cspan(x), mspan(c));
      c -= cl_;
    }
    return std::isfinite(f) && all_finite(c);
  }
  bool eval_derivatives(const Vec& x) {
    const ScopedTime timed(gj_s_);
    g_.resize(n_);
    p_.gradient(cspan(x), mspan(g_));
    aval_.resize(static_cast<Eigen::Index>(js_.size()));
    if (!js_.empty()) p_.jacobian_values(cspan(x), mspan(aval_));
    return all_finite(g_) && all_finite(aval_);
  }
  Vec jac_times(const Vec& dx) const {  // A dx
    Vec y = Vec::Zero(m_);
    for (size_t e = 0; e < js_.size(); ++e) y[js_[e].row] += aval_[e] * dx[js_[e].col];
    return y;
  }
  Vec jac_transpose_times(const Vec& l) const {  // A^T l
    Vec y = Vec::Zero(n_);
    for (size_t e = 0; e < js_.size(); ++e) y[js_[e].col] += aval_[e] * l[js_[e].row];
    return y;
  }
  double hess_quadratic(const Vec& dx) const {  // dx^T H dx
    double q = 0;
    for (size_t e = 0; e < hs_.size(); ++e) {
      const int r = hs_[e].row, c = hs_[e].col;
      q += (r == c ? 1.0 : 2.0) * hval_[e] * dx[r] * dx[c];
    }
    return q;
  }
  void least_squares_multipliers();
  // The Newton step with inertia correction from a shift of at least dw_floor. zero_factorised: K
  // with dw = 0 is already factorised (by measure_stationarity) with those pivot signs.
  bool newton_step(double dw_floor, bool zero_factorised, int zero_positive, int zero_negative, Vec& dx, Vec& dl,
                   double& dw, std::string& why);
  // Factorises K with dw = 0 at the current point and returns the verdict's stationarity measure
  // (verdict.hpp, docs/verdict.md) at the current multipliers, infinity when K has the wrong inertia.
  double measure_stationarity(const Vec& grad_l, bool& factorised, int& positive, int& negative);
  bool line_search(const Vec& dx, const Vec& dl, double dw);
  void finish(SolverExit exit, const std::string& head);

  Problem& p_;
  const SolverOptions& o_;
  const NewtonOptions& no_;
  const IterationObserver& obs_;
  const Stopwatch& clock_;
  SolverReport& rep_;
  const int n_, m_;
  const std::vector<SparsityEntry>& hs_;
  const std::vector<SparsityEntry>& js_;
  Vec cl_;
  KktSystem kkt_;
  double setup_s_;

  Vec x_, lam_, g_, c_, aval_, hval_;
  double f_ = 0;
  // Caller's units from the solved (scaled) numbers: f = f_unit f~, c_k = c_unit_k c~_k,
  // x_i = x~_i / x_scale_i, g_i = g_unit_i g~_i. Empty vectors: the numbers are the caller's.
  double f_unit_ = 1;
  Vec c_unit_, x_scale_, g_unit_;
  Vec caller_gradient(const Vec& v) const { return g_unit_.size() ? Vec(v.cwiseProduct(g_unit_)) : v; }
  double caller_violation() const {
    return c_unit_.size() && m_ > 0 ? c_.cwiseAbs().cwiseProduct(c_unit_).maxCoeff() : inf_norm(c_);
  }
  double caller_x_norm() const { return x_scale_.size() ? inf_norm(Vec(x_.cwiseQuotient(x_scale_))) : inf_norm(x_); }
  double dc_ = 0, h_scale_ = 1, nu_ = 0, dw_last_ = 0;
  // Accepted trial point of the last line search.
  Vec x_new_, c_new_;
  double f_new_ = 0, alpha_ = 0;
  bool soc_used_ = false;
  std::vector<double> residuals_;  // max(violation, relative KKT residual) per iteration
  NewtonDetails details_;
  double fc_s_ = 0, gj_s_ = 0, h_s_ = 0;  // time in the problem's evaluations, for the message
  std::string start_note_;  // for the message
  int n_inertia_ = 0, n_soc_ = 0, n_backtracks_ = 0, n_inexact_ = 0, n_negligible_ = 0;
};

// l minimising |g + A^T l|_2, from the KKT matrix with the identity in the top block.
void NewtonRun::least_squares_multipliers() {
  lam_ = Vec::Zero(m_);
  if (m_ == 0) return;
  const double a = std::max(aval_.size() ? aval_.lpNorm<Eigen::Infinity>() : 0.0, 1e-300);
  kkt_.assemble(nullptr, aval_.data(), 0.0, 1e-8 * a * a);
  int pos = 0, neg = 0;
  if (!kkt_.factorize(pos, neg)) return;
  Vec rhs = Vec::Zero(n_ + m_);
  rhs.head(n_) = -g_;
  bool exact = false;
  const Vec s = kkt_.solve(rhs, 1e-10, exact);
  if (all_finite(s)) lam_ = s.tail(m_);
}

// The Newton step with inertia correction: dw starts at dw_floor (normally 0) and grows until K has
// n positive and m negative pivots. False (with the reason) when no admissible shift is found.
double NewtonRun::measure_stationarity(const Vec& grad_l, bool& factorised, int& positive, int& negative) {
  kkt_.assemble(hval_.data(), aval_.data(), 0.0, dc_);
  factorised = kkt_.factorize(positive, negative, true);
  if (!factorised || positive != n_ || negative != m_) return std::numeric_limits<double>::infinity();
  Vec rhs = Vec::Zero(n_ + m_);
  rhs.head(n_) = -grad_l;
  bool exact = true;
  const Vec s = kkt_.solve(rhs, 1e-14, exact);
  // Plus the multipliers' price of the remaining violation, as the verdict counts it.
  const double decrease = 0.5 * std::abs(grad_l.dot(s.head(n_))) + (m_ > 0 ? std::abs(lam_.dot(c_)) : 0.0);
  if (!std::isfinite(decrease)) return std::numeric_limits<double>::infinity();
  return decrease == 0.0 ? 0.0 : decrease / std::abs(f_);
}

bool NewtonRun::newton_step(double dw_floor, bool zero_factorised, int zero_positive, int zero_negative, Vec& dx,
                            Vec& dl, double& dw, std::string& why) {
  const double dw0 = 1e-4 * h_scale_, dw_min = 1e-20 * h_scale_;
  const double dw_max = no_.max_delta_w * h_scale_;
  dw = dw_floor;
  const auto admissible = [&](double w) {
    kkt_.assemble(hval_.data(), aval_.data(), w, dc_);
    int pos = 0, neg = 0;
    return kkt_.factorize(pos, neg, true) && pos == n_ && neg == m_;
  };
  double dw_failed = -1;  // the largest shift seen to fail in this search
  for (bool first = true;; first = false) {
    int pos = zero_positive, neg = zero_negative;
    bool ok = zero_factorised;
    if (!(first && dw == 0 && zero_factorised)) {
      kkt_.assemble(hval_.data(), aval_.data(), dw, dc_);
      ok = kkt_.factorize(pos, neg, true);
    }
    if (ok && pos == n_ && neg == m_) {
      // The growth overshoots the smallest admissible shift by up to its factor, and an overshooting
      // shift costs twice: a shorter, more gradient-like step, and multipliers inflated by the shift,
      // which make the next Hessian of the Lagrangian more indefinite still. So the smallest
      // admissible shift is bracketed to a factor 8 and 1.5 times the upper end taken (docs/newton.md
      // has the measurements behind both numbers). A shift found by the 8x growth step is not
      // narrowed further.
      if (dw > 0 && dw_failed >= 0) {
        double lo = dw_failed > 0 ? dw_failed : 1e-4 * dw, hi = dw;
        while (hi > 8 * lo) {
          const double mid = std::sqrt(lo * hi);
          (admissible(mid) ? hi : lo) = mid;
        }
        dw = 1.5 * hi;
        if (!admissible(dw)) {
          dw = hi;
          if (!admissible(dw)) {
            why = "inertia correction failed: a shift of " + sci(dw) + " admissible once is no longer";
            return false;
          }
        }
      }
      break;
    }
    dw_failed = dw;
    if (dw == 0)
      dw = dw_last_ == 0 ? dw0 : std::max(dw_min, dw_last_ / 3);
    else
      dw *= dw_last_ == 0 ? 100 : 8;
    // A non-finite shift (a Hessian scale near the overflow limit makes dw_max infinite) must end the
    // search too, and so must the time limit: this loop runs inside one iteration.
    if (clock_.seconds() >= o_.time_limit_s) {
      why = "time limit " + sci(o_.time_limit_s) + " s reached during the inertia correction";
      return false;
    }
    if (!(dw <= dw_max) || !std::isfinite(dw)) {
      why = "inertia correction failed: the KKT matrix has the wrong inertia even with a Hessian shift of " +
            sci(dw) + " (" + (ok ? (pos > n_ ? std::to_string(pos) + " positive pivots of " + std::to_string(n_ + m_)
                                           : std::to_string(neg) + " negative pivots of " + std::to_string(n_ + m_)) + " before the factorisation stopped"
                                 : std::string("zero pivot")) + ")";
      return false;
    }
  }
  if (dw > 0) dw_last_ = dw;
  Vec rhs(n_ + m_);
  rhs.head(n_) = -(g_ + jac_transpose_times(lam_));
  rhs.tail(m_) = -c_;
  bool exact = true;
  const Vec s = kkt_.solve(rhs, std::min(1e-8, residuals_.back()), exact);
  if (!exact) ++n_inexact_;
  if (!all_finite(s)) {
    why = "the KKT solve produced a non-finite step";
    return false;
  }
  dx = s.head(n_);
  dl = s.tail(m_);
  return true;
}

// Armijo backtracking on phi = f + nu |c - cl|_1, with a second-order correction when the full step
// is rejected and does not reduce the infeasibility. On success x_new_, f_new_, c_new_, alpha_ hold
// the accepted point.
bool NewtonRun::line_search(const Vec& dx, const Vec& dl, double dw) {
  constexpr double eta = 1e-4, rho = 0.1;
  const Vec adx = jac_times(dx);
  const double theta0 = one_norm(c_);
  const double pred = theta0 - one_norm(c_ + adx);  // decrease of |c|_1 predicted by the linearisation
  const double gdx = g_.dot(dx);
  const double quad = hess_quadratic(dx) + dw * dx.squaredNorm();
  // Multipliers of a step with a Hessian shift are inflated by the shift (see newton_step): there the
  // penalty follows only what the descent condition below needs, so that it does not license large
  // increases of f for small decreases of |c| far from the solution. Near it dw = 0 and the penalty
  // exceeds the multipliers again, as exactness of the l1 merit wants.
  double nu_needed = m_ > 0 && dw == 0 ? inf_norm(lam_ + dl) : 0.0;
  if (pred > 0) nu_needed = std::max(nu_needed, (gdx + 0.5 * std::max(quad, 0.0)) / ((1 - rho) * pred));
  // The penalty follows the multipliers both ways: one kept at the peak of a transient (multipliers of
  // 1e4 at a poor early iterate) turns the line search into a crawl along the constraints, tiny steps
  // that hardly change |c|.
  if (nu_ < nu_needed || nu_ > 10 * nu_needed) nu_ = 1.1 * nu_needed;
  const double phi0 = f_ + nu_ * theta0;
  // Upper bound on the directional derivative of phi along dx (phi is convex in the constraints).
  const double slope = std::min(gdx - nu_ * pred, 0.0);
  // Differences of phi below this are rounding: besides |phi| itself, f and c evaluated at x rounded to
  // working precision are uncertain by about sum_i |g_i| eps |x_i| (and nu sum |A| eps |x|), which for
  // stiff rods with large internal forces is many ulps of phi.
  const double noise = 10 * kEps * (std::abs(phi0) + (g_.lpNorm<1>() + nu_ * aval_.lpNorm<1>()) * inf_norm(x_));

  const double x_norm = std::max(1.0, inf_norm(x_)), dx_norm = inf_norm(dx);
  double alpha = 1.0;
  Vec xt(n_), ct(m_);
  double ft = 0;
  for (int backtrack = 0; backtrack < 60; ++backtrack) {
    // A backtracked step that rounds away in x is no step: give up rather than accept x itself.
    if (alpha < 1.0 && alpha * dx_norm <= 10 * kEps * x_norm) break;
    xt = x_ + alpha * dx;
    const bool finite = eval_fc(xt, ft, ct);
    const double phit = finite ? ft + nu_ * one_norm(ct) : std::numeric_limits<double>::infinity();
    // Rounding is forgiven for the full step only (near the solution phi cannot decrease any more),
    // never for a backtracked one, which would otherwise creep along an ascent direction.
    if (phit <= phi0 + eta * alpha * slope + (alpha == 1.0 ? noise : 0.0)) {
      x_new_.swap(xt);
      c_new_.swap(ct);
      f_new_ = ft;
      alpha_ = alpha;
      soc_used_ = false;
      return true;
    }
    if (alpha == 1.0 && finite && m_ > 0 && one_norm(ct) >= theta0) {
      // Second-order correction: p with A p = -(c(x + dx) - cl), minimal in the (H + dw I)-norm.
      Vec rhs = Vec::Zero(n_ + m_);
      rhs.tail(m_) = -ct;
      bool exact = true;
      const Vec s = kkt_.solve(rhs, 1e-6, exact);
      Vec xs = xt + s.head(n_), cs(m_);
      double fs = 0;
      if (all_finite(s) && eval_fc(xs, fs, cs) && fs + nu_ * one_norm(cs) <= phi0 + eta * slope + noise) {
        x_new_.swap(xs);
        c_new_.swap(cs);
        f_new_ = fs;
        alpha_ = 1.0;
        soc_used_ = true;
        return true;
      }
    }
    ++n_backtracks_;
    alpha *= 0.5;
  }
  return false;
}

void NewtonRun::finish(SolverExit exit, const std::string& head) {
  rep_.exit = exit;
  rep_.x.assign(x_.data(), x_.data() + n_);
  rep_.wall_time_s = clock_.seconds();
  NewtonDetails& d = details_;
  d.inertia_corrections = n_inertia_;
  d.second_order_corrections = n_soc_;
  d.backtracks = n_backtracks_;
  d.regularised_steps = n_inexact_;
  d.factorizations = kkt_.factorizations;
  d.solves = kkt_.solves;
  d.dense_rows = kkt_.dense_rows();
  d.delta_c = dc_;
  d.setup_s = setup_s_;
  d.factorization_s = kkt_.factor_s;
  d.solve_s = kkt_.solve_s;
  d.energy_and_constraints_s = fc_s_;
  d.gradient_and_jacobian_s = gj_s_;
  d.hessian_s = h_s_;
  std::string msg = "newton: " + head + " (" + std::to_string(n_inertia_) + " iterations with inertia correction, " +
                    std::to_string(n_soc_) + " second-order corrections, " + std::to_string(n_backtracks_) +
                    " backtracks, " + std::to_string(n_inexact_) + " regularised steps, delta_c " + sci(dc_) +
                    "; " + sci(setup_s_) + " s to order and analyse the KKT pattern, " + std::to_string(kkt_.factorizations) +
                    (kkt_.supernodal() ? " supernodal" : "") + " factorisations" +
                    (kkt_.factorisation_threads() > 1 ? " (on " + std::to_string(kkt_.factorisation_threads()) + " threads)" : "") +
                    " in " + sci(kkt_.factor_s) + " s, " + std::to_string(kkt_.solves) + " solves in " +
                    sci(kkt_.solve_s) + " s; evaluations: f and c " + sci(fc_s_) + " s, g and J " + sci(gj_s_) +
                    " s, Hessian " + sci(h_s_) + " s; " + sci(clock_.seconds()) + " s in all" + start_note_ + ")";
  const auto tail = [&](const char* what, const std::vector<double>& v) {
    const size_t shown = 25, from = v.size() > shown ? v.size() - shown : 0;
    msg += std::string("; ") + what;
    if (from > 0) msg += " (last " + std::to_string(shown) + " of " + std::to_string(v.size()) + ")";
    msg += ":";
    for (size_t i = from; i < v.size(); ++i) msg.append(" ").append(sci(v[i]));
  };
  tail("stationarity", d.stationarity);
  tail("KKT residuals", residuals_);
  rep_.message = msg;
  rep_.details = d;
}

void NewtonRun::run() {
  x_ = Eigen::Map<const Vec>(rep_.x.data(), n_);
  if (!kkt_.analysed()) return finish(SolverExit::Failure, "symbolic analysis of the KKT pattern failed");
  const double x0_norm = std::max(1.0, inf_norm(x_));
  if (!eval_fc(x_, f_, c_) || !eval_derivatives(x_)) {
    rep_.iterations = 0;
    return finish(SolverExit::Diverged, "non-finite energy, constraints or derivatives at the start point");
  }
  hval_.resize(static_cast<Eigen::Index>(hs_.size()));
  least_squares_multipliers();
  // In the unit-free numbers the multipliers are forces in units of B / L^2, small at smooth starts.
  // Estimates far above that belong to a kinked start, and the indefinite share they give the Hessian
  // of the Lagrangian sends the first shifts and multipliers climbing (docs/newton.md): start those
  // from zero multipliers, as Ipopt's constr_mult_init_max does. Only unit-free numbers give "large" a
  // meaning, so in a problem's own units the estimate is kept unless the option says otherwise.
  const double lam_max = !std::isnan(no_.max_initial_multiplier) ? no_.max_initial_multiplier
                         : x_scale_.size()                         ? 100.0
                                                                   : std::numeric_limits<double>::infinity();
  if (m_ > 0 && inf_norm(lam_) > lam_max) {
    start_note_ = "; started from zero multipliers (least-squares estimate " + sci(inf_norm(lam_)) + " > " + sci(lam_max) + ")";
    details_.zero_start_multipliers = true;
    lam_.setZero();
  }
  const double dc_rel = no_.delta_c;
  bool dc_set = false;

  for (int k = 0;; ++k) {
    rep_.iterations = k;
    const Vec grad_l = g_ + jac_transpose_times(lam_);
    const double viol = caller_violation();
    const double stat = inf_norm(caller_gradient(grad_l)) / std::max(1.0, inf_norm(caller_gradient(g_)));
    residuals_.push_back(std::max(viol, stat));
    if (!hs_.empty()) {
      const ScopedTime timed(h_s_);
      p_.hessian_values(cspan(x_), 1.0, cspan(lam_), mspan(hval_));
    }
    if (!all_finite(hval_)) return finish(SolverExit::Diverged, "non-finite Hessian at iteration " + std::to_string(k));
    const double h_max = hval_.size() ? hval_.lpNorm<Eigen::Infinity>() : 0.0;
    h_scale_ = h_max > 0 ? h_max : 1.0;
    if (!dc_set) {
      // dc has the units of c^2 / f: scale it by max|A|^2 / max|H|.
      const double a_max = aval_.size() ? aval_.lpNorm<Eigen::Infinity>() : 0.0;
      dc_ = dc_rel * (a_max > 0 ? a_max * a_max : 1.0) / h_scale_;
      dc_set = true;
    }
    // The stopping test is the verdict's stationarity measure (the energy Newton's model on the
    // constraints still predicts can be lost, relative), from the factorisation the step reuses.
    bool zero_factorised = false;
    int zero_positive = 0, zero_negative = 0;
    const double measure = measure_stationarity(grad_l, zero_factorised, zero_positive, zero_negative);
    details_.kkt_residuals.push_back(stat);
    details_.stationarity.push_back(measure);
    IterationRecord rec{k, f_ * f_unit_, viol, clock_.seconds(), 0};
    rec.kkt_residual = stat;
    rep_.history.push_back(rec);
    if (obs_) obs_(rec);

    if (viol <= o_.constraint_tolerance && measure <= o_.tolerance)
      return finish(SolverExit::Success, "converged in " + std::to_string(k) + " iterations");
    if (k >= o_.max_iterations)
      return finish(SolverExit::IterationLimit, "iteration limit " + std::to_string(o_.max_iterations) + " reached");
    if (clock_.seconds() >= o_.time_limit_s)
      return finish(SolverExit::TimeLimit, "time limit " + sci(o_.time_limit_s) + " s reached after " +
                                               std::to_string(k) + " iterations");

    // A failed line search is retried with a larger Hessian shift (a shorter, more gradient-like step).
    bool accepted = false, shifted = false;
    double dw_floor = 0, dw = 0;
    std::string why;
    Vec dx, dl;
    for (int attempt = 0; attempt < 4 && !accepted; ++attempt) {
      if (!newton_step(dw_floor, attempt == 0 && zero_factorised, zero_positive, zero_negative, dx, dl, dw, why))
        return finish(clock_.seconds() >= o_.time_limit_s ? SolverExit::TimeLimit : SolverExit::Failure, why);
      shifted = shifted || dw > 0;
      accepted = line_search(dx, dl, dw);
      if (!accepted) dw_floor = std::max(10 * dw, 1e-4 * h_scale_);
    }
    if (shifted) ++n_inertia_;
    if (!accepted)
      return finish(SolverExit::Failure,
                    "line search failed at iteration " + std::to_string(k) +
                        ": no sufficient decrease of the l1 merit function, even with Hessian shifts up to " + sci(dw) +
                        " (KKT residual " + sci(residuals_.back()) +
                        (residuals_.back() < 1e3 * std::max(o_.tolerance, o_.constraint_tolerance)
                             ? ", probably at the rounding floor of this problem's scaling)"
                             : ", far from converged: are the derivatives consistent with the energy and constraints?)"));
    if (soc_used_) ++n_soc_;
    if (o_.verbose)
      std::fprintf(stderr, "newton %4d  f %+.10e  |c| %.2e  kkt %.2e  measure %.2e  dw %.1e  alpha %.3g%s  |dx| %.2e  |dl| %.2e  nu %.2e\n",
                   k, f_, viol, stat, measure, dw, alpha_, soc_used_ ? " soc" : "", inf_norm(dx), inf_norm(dl), nu_);

    // Steps below the rounding of x and l change nothing: the residual is at its floor for this
    // scaling of the problem. Three in a row end the run instead of spinning to the iteration limit.
    const bool negligible = alpha_ * inf_norm(dx) <= 10 * kEps * std::max(1.0, inf_norm(x_)) &&
                            alpha_ * inf_norm(dl) <= 10 * kEps * std::max(1.0, inf_norm(lam_)) && !soc_used_;
    n_negligible_ = negligible ? n_negligible_ + 1 : 0;
    x_.swap(x_new_);
    c_.swap(c_new_);
    f_ = f_new_;
    lam_ += alpha_ * dl;
    rep_.x.assign(x_.data(), x_.data() + n_);  // so that even an exception leaves the last iterate
    rep_.iterations = k + 1;
    if (!eval_derivatives(x_) || !all_finite(lam_))
      return finish(SolverExit::Diverged, "non-finite gradient, Jacobian or multipliers at iteration " + std::to_string(k + 1));
    if (n_negligible_ >= 3) {
      rep_.iterations = k + 1;
      return finish(SolverExit::Failure,
                    "stalled after " + std::to_string(k + 1) + " iterations: the Newton steps are below the rounding of x; "
                    "KKT residual " + sci(residuals_.back()) + " is the attainable precision at this scaling (tolerances " +
                    sci(o_.tolerance) + ", " + sci(o_.constraint_tolerance) + ")");
    }
    if (inf_norm(x_) > 1e20 * x0_norm)
      return finish(SolverExit::Diverged, "|x| grew beyond 1e20 times its start value at iteration " + std::to_string(k + 1));
  }
}

}  // namespace

bool NewtonOptions::is_valid(std::string& error) const {
  if (!(delta_c > 0) || !std::isfinite(delta_c)) error = "newton_delta_c must be positive and finite (the elimination order relies on dc > 0)";
  else if (!(max_delta_w > 0)) error = "newton_max_delta_w must be positive";
  else if (!std::isnan(max_initial_multiplier) && !(max_initial_multiplier >= 0))
    error = "newton_max_initial_multiplier must be non-negative";
  else return true;
  return false;
}

bool NewtonOptions::parse(const SolverOptions& options, NewtonOptions& out, std::string& error) {
  out = NewtonOptions{};
  for (const auto& [key, text] : options.extra) {
    if (key == "newton_factorisation") {
      const auto f = from_string<KktFactorisation>(text);
      if (!f) {
        error = "option newton_factorisation: '" + text + "' is not " + expected_words<KktFactorisation>();
        return false;
      }
      out.factorisation = *f;
      continue;
    }
    double v = 0;
    std::size_t used = 0;
    try {
      v = std::stod(text, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != text.size()) {
      error = "option " + key + ": '" + text + "' is not a number";
      return false;
    }
    if (key == "newton_delta_c") out.delta_c = v;
    else if (key == "newton_max_delta_w") out.max_delta_w = v;
    else if (key == "newton_max_initial_multiplier") out.max_initial_multiplier = v;
    else if (key == "newton_scaling" && (v == 0 || v == 1)) out.scaling = v != 0;
    else if (key == "newton_scaling") {
      error = "option newton_scaling: must be 0 or 1, not " + text;
      return false;
    } else {
      error = "unknown option '" + key +
              "' (newton reads newton_delta_c, newton_max_delta_w, newton_max_initial_multiplier, newton_scaling, newton_factorisation)";
      return false;
    }
  }
  if (!out.is_valid(error)) return false;
  return true;
}

SolverReport solve_with_newton(Problem& problem, const SolverOptions& options, const IterationObserver& observer) {
  Stopwatch clock;
  SolverReport rep;
  auto refuse = [&](const std::string& why) {
    rep.exit = SolverExit::Refused;
    rep.message = "newton: " + why;
    rep.wall_time_s = clock.seconds();
    return rep;
  };
  std::unique_ptr<ScaledProblem> scaled;  // rep.x is in its numbers while this is set
  try {
    const int n = problem.num_variables(), m = problem.num_constraints();
    if (n <= 0) return refuse("the problem has no variables");
    if (m < 0) return refuse("negative number of constraints");
    rep.x.assign(n, 0.0);
    problem.start_point(rep.x);
    if (!problem.has_hessian())
      return refuse("needs the exact Hessian of the Lagrangian, and this problem provides none (has_hessian() is false)");
    std::vector<double> lo(n), hi(n);
    problem.variable_bounds(lo, hi);
    for (int i = 0; i < n; ++i)
      if (std::isfinite(lo[i]) || std::isfinite(hi[i]))
        return refuse("handles no variable bounds, and variable " + std::to_string(i) + " has a finite bound");
    std::vector<double> cl(m), cu(m);
    problem.constraint_bounds(cl, cu);
    for (int k = 0; k < m; ++k)
      if (!(cl[k] == cu[k]) || !std::isfinite(cl[k]))
        return refuse("handles equality constraints only, and constraint " + std::to_string(k) +
                      " is an inequality (cl != cu)");
    for (const auto& e : problem.jacobian_structure())
      if (e.row < 0 || e.row >= m || e.col < 0 || e.col >= n) return refuse("Jacobian structure entry out of range");
    for (const auto& e : problem.hessian_structure())
      if (e.row < 0 || e.row >= n || e.col < 0 || e.col >= n) return refuse("Hessian structure entry out of range");

    // Unit-free numbers when the problem suggests scales (Problem::scaling): the inertia shift, the
    // merit's penalty and the regularisation then mean the same in metres and in millimetres; the
    // stopping tests stay in the caller's units (report_unscaled). The iterates are mapped back
    // before they leave.
    NewtonOptions no;
    std::string error;
    if (!NewtonOptions::parse(options, no, error)) return refuse(error);
    if (no.scaling)
      if (auto sp = ScaledProblem::from_suggestion(problem)) {
        sp->constraint_bounds(cl, cu);
        sp->start_point(rep.x);
        scaled = std::move(sp);  // only now is rep.x in its numbers
      }
    Problem& solved = scaled ? static_cast<Problem&>(*scaled) : problem;
    Vec clv = Eigen::Map<const Vec>(cl.data(), m);
    NewtonRun run(solved, options, no, observer, clock, rep, std::move(clv));
    if (scaled) run.report_unscaled(*scaled);
    run.run();
  } catch (const std::exception& e) {
    rep.exit = SolverExit::Failure;
    rep.message = std::string("newton: stopped by an exception: ") + e.what();
  } catch (...) {
    rep.exit = SolverExit::Failure;
    rep.message = "newton: stopped by an unknown exception";
  }
  if (scaled && static_cast<int>(rep.x.size()) == problem.num_variables()) scaled->unscale(rep.x);
  rep.wall_time_s = clock.seconds();
  return rep;
}

}  // namespace iss
