#include "iss/problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace iss {

void Problem::variable_bounds(std::span<double> lo, std::span<double> hi) const {
  std::fill(lo.begin(), lo.end(), -std::numeric_limits<double>::infinity());
  std::fill(hi.begin(), hi.end(), std::numeric_limits<double>::infinity());
}

void Problem::constraint_bounds(std::span<double> cl, std::span<double> cu) const {
  std::fill(cl.begin(), cl.end(), 0.0);
  std::fill(cu.begin(), cu.end(), 0.0);
}

const std::vector<SparsityEntry>& Problem::hessian_structure() const {
  static const std::vector<SparsityEntry> none;
  return none;
}

void Problem::hessian_values(std::span<const double>, double, std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem provides no Hessian");
}

void Problem::energy_residuals(std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem offers no least-squares form of its energy");
}

const std::vector<SparsityEntry>& Problem::energy_residual_jacobian_structure() const {
  static const std::vector<SparsityEntry> none;
  return none;
}

void Problem::energy_residual_jacobian_values(std::span<const double>, std::span<double>) {
  throw std::logic_error("this problem offers no least-squares form of its energy");
}

ScaledProblem::ScaledProblem(Problem& inner, double objective_scale, std::vector<double> variable_scales,
                             std::vector<double> constraint_scales)
    : p_(inner), so_(objective_scale), sx_(std::move(variable_scales)), sc_(std::move(constraint_scales)) {
  auto ok = [](double v) { return std::isfinite(v) && v > 0; };
  if (!ok(so_) || static_cast<int>(sx_.size()) != p_.num_variables() ||
      static_cast<int>(sc_.size()) != p_.num_constraints() || !std::all_of(sx_.begin(), sx_.end(), ok) ||
      !std::all_of(sc_.begin(), sc_.end(), ok))
    throw std::invalid_argument("ScaledProblem: scales must be positive, finite and one per variable and constraint");
  x_.resize(sx_.size());
  lam_.resize(sc_.size());
}

bool ScaledProblem::suggested(const Problem& inner, double& objective_scale, std::vector<double>& variable_scales,
                              std::vector<double>& constraint_scales) {
  objective_scale = 1.0;
  variable_scales.assign(inner.num_variables(), 1.0);
  constraint_scales.assign(inner.num_constraints(), 1.0);
  return inner.scaling(objective_scale, variable_scales, constraint_scales);
}

std::unique_ptr<ScaledProblem> ScaledProblem::from_suggestion(Problem& inner) {
  double so = 1.0;
  std::vector<double> sx, sc;
  if (!suggested(inner, so, sx, sc)) return nullptr;
  return std::make_unique<ScaledProblem>(inner, so, std::move(sx), std::move(sc));
}

std::span<const double> ScaledProblem::inner_x(std::span<const double> x) {
  for (size_t i = 0; i < x_.size(); ++i) x_[i] = x[i] / sx_[i];
  return x_;
}

void ScaledProblem::start_point(std::span<double> x) const {
  p_.start_point(x);
  for (size_t i = 0; i < sx_.size(); ++i) x[i] *= sx_[i];
}

void ScaledProblem::variable_bounds(std::span<double> lo, std::span<double> hi) const {
  p_.variable_bounds(lo, hi);
  for (size_t i = 0; i < sx_.size(); ++i) lo[i] *= sx_[i], hi[i] *= sx_[i];
}

void ScaledProblem::constraint_bounds(std::span<double> cl, std::span<double> cu) const {
  p_.constraint_bounds(cl, cu);
  for (size_t k = 0; k < sc_.size(); ++k) cl[k] *= sc_[k], cu[k] *= sc_[k];
}

double ScaledProblem::energy(std::span<const double> x) { return so_ * p_.energy(inner_x(x)); }

void ScaledProblem::gradient(std::span<const double> x, std::span<double> g) {
  p_.gradient(inner_x(x), g);
  for (size_t i = 0; i < sx_.size(); ++i) g[i] *= so_ / sx_[i];
}

bool ScaledProblem::gradient_term_magnitudes(std::span<const double> x, std::span<double> t) {
  if (!p_.gradient_term_magnitudes(inner_x(x), t)) return false;
  for (size_t i = 0; i < sx_.size(); ++i) t[i] *= so_ / sx_[i];
  return true;
}

bool ScaledProblem::representation_rounding(std::span<const double> x, std::span<double> r) {
  if (!p_.representation_rounding(inner_x(x), r)) return false;
  for (size_t i = 0; i < sx_.size(); ++i) r[i] *= sx_[i];
  return true;
}

void ScaledProblem::constraints(std::span<const double> x, std::span<double> c) {
  p_.constraints(inner_x(x), c);
  for (size_t k = 0; k < sc_.size(); ++k) c[k] *= sc_[k];
}

void ScaledProblem::jacobian_values(std::span<const double> x, std::span<double> values) {
  p_.jacobian_values(inner_x(x), values);
  const auto& js = p_.jacobian_structure();
  for (size_t e = 0; e < js.size(); ++e) values[e] *= sc_[js[e].row] / sx_[js[e].col];
}

// grad^2 of  w so f + sum_k l~_k sc_k c_k  in x~ = sx x:  D^-1 (inner Hessian at w so, l~ sc) D^-1.
void ScaledProblem::hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                                   std::span<double> values) {
  for (size_t k = 0; k < sc_.size(); ++k) lam_[k] = lambda[k] * sc_[k];
  p_.hessian_values(inner_x(x), obj_factor * so_, lam_, values);
  const auto& hs = p_.hessian_structure();
  for (size_t e = 0; e < hs.size(); ++e) values[e] /= sx_[hs[e].row] * sx_[hs[e].col];
}

void ScaledProblem::energy_residuals(std::span<const double> x, std::span<double> r) {
  p_.energy_residuals(inner_x(x), r);
  const double s = std::sqrt(so_);
  for (double& v : r) v *= s;
}

void ScaledProblem::energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) {
  p_.energy_residual_jacobian_values(inner_x(x), values);
  const double s = std::sqrt(so_);
  const auto& rs = p_.energy_residual_jacobian_structure();
  for (size_t e = 0; e < rs.size(); ++e) values[e] *= s / sx_[rs[e].col];
}

void ScaledProblem::unscale(std::span<double> x) const {
  for (size_t i = 0; i < sx_.size(); ++i) x[i] /= sx_[i];
}

double max_violation(std::span<const double> c, std::span<const double> cl, std::span<const double> cu) {
  double v = 0.0;
  for (size_t k = 0; k < c.size(); ++k) {
    if (!std::isfinite(c[k])) return std::numeric_limits<double>::infinity();
    v = std::max({v, cl[k] - c[k], c[k] - cu[k]});
  }
  return v;
}

}  // namespace iss
