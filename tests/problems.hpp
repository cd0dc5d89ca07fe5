#pragma once
// Small nonlinear programs with known solutions, shared by the back-ends' tests and benchmarks:
// Hock & Schittkowski problems 6, 7, 39 and 71 (W. Hock, K. Schittkowski, Test Examples for Nonlinear
// Programming Codes, 1981), a linear function on a sphere, an inconsistent pair of equalities, and
// distance energies on spheres and circles in least-squares form (for the Gauss-Newton back-ends).
// Every problem has its exact gradient, sparse Jacobian and lower-triangle Hessian of the Lagrangian
// (test_ipopt.cpp checks them against finite differences), its start point, and x_star / f_star.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <span>
#include <vector>

#include "iss/problem.hpp"

namespace iss::test {

// Every entry of an m x n matrix, row by row.
inline std::vector<SparsityEntry> dense_structure(int m, int n) {
  std::vector<SparsityEntry> s;
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < n; ++c) s.push_back({r, c});
  return s;
}

// Sizes, start point and sparsity fixed at construction; every row an equality c = 0 unless a
// subclass says otherwise. Subclasses give the values.
class SmallProblem : public Problem {
 public:
  SmallProblem(std::vector<double> x0, int m, std::vector<SparsityEntry> jacobian, std::vector<SparsityEntry> hessian)
      : x0_(std::move(x0)), m_(m), jacobian_(std::move(jacobian)), hessian_(std::move(hessian)) {}
  int num_variables() const override { return static_cast<int>(x0_.size()); }
  int num_constraints() const override { return m_; }
  void start_point(std::span<double> x) const override { std::copy(x0_.begin(), x0_.end(), x.begin()); }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return jacobian_; }
  bool has_hessian() const override { return !hessian_.empty(); }
  const std::vector<SparsityEntry>& hessian_structure() const override { return hessian_; }
  const std::vector<double>& start() const { return x0_; }

 private:
  std::vector<double> x0_;
  int m_;
  std::vector<SparsityEntry> jacobian_, hessian_;
};

// HS6: min (1 - x1)^2 s.t. 10 (x2 - x1^2) = 0, start (-1.2, 1); x* = (1, 1), f* = 0. Its energy is
// also offered as one residual, f = 1/2 r^2 with r = sqrt(2) (1 - x1).
class HS6 : public SmallProblem {
 public:
  HS6() : SmallProblem({-1.2, 1.0}, 1, {{0, 0}, {0, 1}}, {{0, 0}}) {}
  const std::vector<double> x_star{1.0, 1.0};
  const double f_star = 0.0;
  double energy(std::span<const double> x) override { return (1 - x[0]) * (1 - x[0]); }
  void gradient(std::span<const double> x, std::span<double> g) override { g[0] = -2 * (1 - x[0]), g[1] = 0; }
  void constraints(std::span<const double> x, std::span<double> c) override { c[0] = 10 * (x[1] - x[0] * x[0]); }
  void jacobian_values(std::span<const double> x, std::span<double> v) override { v[0] = -20 * x[0], v[1] = 10; }
  void hessian_values(std::span<const double>, double of, std::span<const double> l, std::span<double> v) override {
    v[0] = 2 * of - 20 * l[0];
  }
  int num_energy_residuals() const override { return 1; }
  void energy_residuals(std::span<const double> x, std::span<double> r) override { r[0] = std::sqrt(2.0) * (1 - x[0]); }
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override { return residual_jacobian_; }
  void energy_residual_jacobian_values(std::span<const double>, std::span<double> v) override {
    v[0] = -std::sqrt(2.0);
  }

 private:
  std::vector<SparsityEntry> residual_jacobian_{{0, 0}};
};

// HS7: min ln(1 + x1^2) - x2 s.t. (1 + x1^2)^2 + x2^2 - 4 = 0, start (2, 2); x* = (0, sqrt 3),
// f* = -sqrt 3.
class HS7 : public SmallProblem {
 public:
  HS7() : SmallProblem({2.0, 2.0}, 1, {{0, 0}, {0, 1}}, {{0, 0}, {1, 1}}) {}
  const std::vector<double> x_star{0.0, std::sqrt(3.0)};
  const double f_star = -std::sqrt(3.0);
  double energy(std::span<const double> x) override { return std::log(1 + x[0] * x[0]) - x[1]; }
  void gradient(std::span<const double> x, std::span<double> g) override {
    g[0] = 2 * x[0] / (1 + x[0] * x[0]), g[1] = -1;
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    const double a = 1 + x[0] * x[0];
    c[0] = a * a + x[1] * x[1] - 4;
  }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    v[0] = 4 * x[0] * (1 + x[0] * x[0]), v[1] = 2 * x[1];
  }
  void hessian_values(std::span<const double> x, double of, std::span<const double> l, std::span<double> v) override {
    const double s = 1 + x[0] * x[0];
    v[0] = of * 2 * (1 - x[0] * x[0]) / (s * s) + l[0] * (4 + 12 * x[0] * x[0]);
    v[1] = 2 * l[0];
  }
};

// HS39: min -x1 s.t. x2 - x1^3 - x3^2 = 0, x1^2 - x2 - x4^2 = 0, start (2, 2, 2, 2);
// x* = (1, 1, 0, 0), f* = -1.
class HS39 : public SmallProblem {
 public:
  HS39()
      : SmallProblem({2.0, 2.0, 2.0, 2.0}, 2, {{0, 0}, {0, 1}, {0, 2}, {1, 0}, {1, 1}, {1, 3}}, {{0, 0}, {2, 2}, {3, 3}}) {}
  const std::vector<double> x_star{1.0, 1.0, 0.0, 0.0};
  const double f_star = -1.0;
  double energy(std::span<const double> x) override { return -x[0]; }
  void gradient(std::span<const double>, std::span<double> g) override { g[0] = -1, g[1] = g[2] = g[3] = 0; }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = x[1] - x[0] * x[0] * x[0] - x[2] * x[2];
    c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
  }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    v[0] = -3 * x[0] * x[0], v[1] = 1, v[2] = -2 * x[2];
    v[3] = 2 * x[0], v[4] = -1, v[5] = -2 * x[3];
  }
  void hessian_values(std::span<const double> x, double, std::span<const double> l, std::span<double> v) override {
    v[0] = -6 * x[0] * l[0] + 2 * l[1];
    v[1] = -2 * l[0];
    v[2] = -2 * l[1];
  }
};

// HS71: bounds 1 <= x <= 5, an inequality x1 x2 x3 x4 >= 25 and an equality |x|^2 = 40; start
// (1, 5, 5, 1); x* = (1, 4.74299963, 3.82114998, 1.37940829), f* = 17.0140173 (the published digits).
class HS71 : public SmallProblem {
 public:
  HS71() : SmallProblem({1, 5, 5, 1}, 2, dense_structure(2, 4), lower_triangle()) {}
  const std::vector<double> x_star{1.0, 4.74299963, 3.82114998, 1.37940829};
  const double f_star = 17.0140173;
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override {
    std::fill(lo.begin(), lo.end(), 1.0);
    std::fill(hi.begin(), hi.end(), 5.0);
  }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    cl[0] = 25, cu[0] = std::numeric_limits<double>::infinity();
    cl[1] = cu[1] = 40;
  }
  double energy(std::span<const double> x) override { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; }
  void gradient(std::span<const double> x, std::span<double> g) override {
    g[0] = x[3] * (2 * x[0] + x[1] + x[2]);
    g[1] = x[0] * x[3];
    g[2] = x[0] * x[3] + 1;
    g[3] = x[0] * (x[0] + x[1] + x[2]);
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = x[0] * x[1] * x[2] * x[3];
    c[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
  }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    v[0] = x[1] * x[2] * x[3], v[1] = x[0] * x[2] * x[3], v[2] = x[0] * x[1] * x[3], v[3] = x[0] * x[1] * x[2];
    for (int i = 0; i < 4; ++i) v[4 + i] = 2 * x[i];
  }
  void hessian_values(std::span<const double> x, double of, std::span<const double> l, std::span<double> v) override {
    // order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3)
    v[0] = of * 2 * x[3] + 2 * l[1];
    v[1] = of * x[3] + l[0] * x[2] * x[3];
    v[2] = 2 * l[1];
    v[3] = of * x[3] + l[0] * x[1] * x[3];
    v[4] = l[0] * x[0] * x[3];
    v[5] = 2 * l[1];
    v[6] = of * (2 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
    v[7] = of * x[0] + l[0] * x[0] * x[2];
    v[8] = of * x[0] + l[0] * x[0] * x[1];
    v[9] = 2 * l[1];
  }

 private:
  static std::vector<SparsityEntry> lower_triangle() {
    std::vector<SparsityEntry> s;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c <= r; ++c) s.push_back({r, c});
    return s;
  }
};

// min c.x on the unit sphere |x|^2 = 1, from x0: x* = -c/|c|, f* = -|c|.
class LinearOnSphere : public SmallProblem {
 public:
  LinearOnSphere(std::vector<double> c, std::vector<double> x0)
      : SmallProblem(std::move(x0), 1, dense_structure(1, static_cast<int>(c.size())), diagonal(c.size())),
        c_(std::move(c)) {
    const double norm = std::sqrt(std::inner_product(c_.begin(), c_.end(), c_.begin(), 0.0));
    for (double ci : c_) x_star.push_back(-ci / norm);
    f_star = -norm;
  }
  std::vector<double> x_star;
  double f_star = 0;
  double energy(std::span<const double> x) override { return std::inner_product(c_.begin(), c_.end(), x.begin(), 0.0); }
  void gradient(std::span<const double>, std::span<double> g) override { std::copy(c_.begin(), c_.end(), g.begin()); }
  void constraints(std::span<const double> x, std::span<double> r) override {
    r[0] = std::inner_product(x.begin(), x.end(), x.begin(), 0.0) - 1.0;
  }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    for (size_t i = 0; i < c_.size(); ++i) v[i] = 2 * x[i];
  }
  void hessian_values(std::span<const double>, double, std::span<const double> l, std::span<double> v) override {
    std::fill(v.begin(), v.end(), 2 * l[0]);
  }

 private:
  static std::vector<SparsityEntry> diagonal(size_t n) {
    std::vector<SparsityEntry> s;
    for (int i = 0; i < static_cast<int>(n); ++i) s.push_back({i, i});
    return s;
  }
  std::vector<double> c_;
};

// x1 = 1 and x1 = 2 at once, objective |x|^2: no feasible point; the least violation is 1/2, at
// x1 = 1.5.
class InconsistentPair : public SmallProblem {
 public:
  explicit InconsistentPair(std::vector<double> x0)
      : SmallProblem(std::move(x0), 2, {{0, 0}, {1, 0}}, {{0, 0}, {1, 1}}) {}
  double energy(std::span<const double> x) override { return x[0] * x[0] + x[1] * x[1]; }
  void gradient(std::span<const double> x, std::span<double> g) override { g[0] = 2 * x[0], g[1] = 2 * x[1]; }
  void constraints(std::span<const double> x, std::span<double> c) override { c[0] = x[0] - 1, c[1] = x[0] - 2; }
  void jacobian_values(std::span<const double>, std::span<double> v) override { v[0] = v[1] = 1; }
  void hessian_values(std::span<const double>, double of, std::span<const double>, std::span<double> v) override {
    v[0] = v[1] = 2 * of;
  }
};

// ---- Distance energies in least-squares form ------------------------------------------------------

inline double norm2(const std::vector<double>& v) {
  return std::sqrt(std::inner_product(v.begin(), v.end(), v.begin(), 0.0));
}

// f = 1/2 |x - a|^2, offered as residuals r = x - a when `residuals` is set; counts its residual
// and residual-Jacobian evaluations, and how many were at the same point as the one before.
class DistanceEnergy : public Problem {
 public:
  DistanceEnergy(std::vector<double> a, std::vector<double> x0, bool residuals)
      : a_(std::move(a)), x0_(std::move(x0)), residuals_(residuals) {
    for (int i = 0; i < static_cast<int>(a_.size()); ++i) rs_.push_back({i, i});
  }
  int num_variables() const override { return static_cast<int>(a_.size()); }
  void start_point(std::span<double> x) const override { std::copy(x0_.begin(), x0_.end(), x.begin()); }
  double energy(std::span<const double> x) override {
    double f = 0;
    for (size_t i = 0; i < a_.size(); ++i) f += 0.5 * (x[i] - a_[i]) * (x[i] - a_[i]);
    return f;
  }
  void gradient(std::span<const double> x, std::span<double> g) override {
    for (size_t i = 0; i < a_.size(); ++i) g[i] = x[i] - a_[i];
  }
  int num_energy_residuals() const override { return residuals_ ? num_variables() : 0; }
  void energy_residuals(std::span<const double> x, std::span<double> r) override {
    if (!residuals_) Problem::energy_residuals(x, r);
    note(x, last_r_, residual_calls, repeated_residual_calls);
    for (size_t i = 0; i < a_.size(); ++i) r[i] = x[i] - a_[i];
  }
  const std::vector<SparsityEntry>& energy_residual_jacobian_structure() const override { return rs_; }
  void energy_residual_jacobian_values(std::span<const double> x, std::span<double> v) override {
    note(x, last_j_, jacobian_calls, repeated_jacobian_calls);
    std::fill(v.begin(), v.end(), 1.0);
  }
  int residual_calls = 0, repeated_residual_calls = 0, jacobian_calls = 0, repeated_jacobian_calls = 0;

 protected:
  static void note(std::span<const double> x, std::vector<double>& last, int& calls, int& repeats) {
    ++calls;
    if (std::equal(x.begin(), x.end(), last.begin(), last.end())) ++repeats;
    last.assign(x.begin(), x.end());
  }
  std::vector<double> last_r_, last_j_;
  std::vector<double> a_, x0_;
  bool residuals_;
  std::vector<SparsityEntry> rs_;
};

// Projection onto the sphere |x| = R, written as the constraint |x|^2 with cl = cu = R^2.
// Optimum R a / |a|. Variants: the constraint as an inequality, finite variable bounds, and the
// Jacobian entry of x_0 split into two triplets (which back-ends must sum).
class SphereProjection : public DistanceEnergy {
 public:
  struct Variant {
    bool residuals = true, inequality = false, bounded = false, split_entry = false;
    double radius = 1.0;
  };
  SphereProjection(std::vector<double> a, std::vector<double> x0, Variant v)
      : DistanceEnergy(std::move(a), std::move(x0), v.residuals), v_(v) {
    if (v.split_entry) js_.push_back({0, 0});
    for (int i = 0; i < num_variables(); ++i) js_.push_back({0, i});
  }
  std::vector<double> optimum() const {
    std::vector<double> x = a_;
    const double s = v_.radius / norm2(a_);
    for (double& xi : x) xi *= s;
    return x;
  }
  int num_constraints() const override { return 1; }
  void variable_bounds(std::span<double> lo, std::span<double> hi) const override {
    Problem::variable_bounds(lo, hi);
    if (v_.bounded) hi[0] = 10.0;
  }
  void constraint_bounds(std::span<double> cl, std::span<double> cu) const override {
    cl[0] = v_.inequality ? -std::numeric_limits<double>::infinity() : v_.radius * v_.radius;
    cu[0] = v_.radius * v_.radius;
  }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = 0;
    for (size_t i = 0; i < a_.size(); ++i) c[0] += x[i] * x[i];
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    size_t e = 0;
    if (v_.split_entry) {
      v[e++] = 0.5 * x[0];  // 2 x_0 = 0.5 x_0 + 1.5 x_0
      v[e++] = 1.5 * x[0];
      for (size_t i = 1; i < a_.size(); ++i) v[e++] = 2 * x[i];
    } else {
      for (size_t i = 0; i < a_.size(); ++i) v[e++] = 2 * x[i];
    }
  }

 private:
  Variant v_;
  std::vector<SparsityEntry> js_;
};

// K independent pairs (x_2i, x_2i+1), each on the unit circle: sparse rows of two variables each.
// Optimum: each pair of a normalised.
class CirclePairs : public DistanceEnergy {
 public:
  CirclePairs(std::vector<double> a, std::vector<double> x0) : DistanceEnergy(std::move(a), std::move(x0), true) {
    for (int k = 0; k < num_constraints(); ++k) {
      js_.push_back({k, 2 * k});
      js_.push_back({k, 2 * k + 1});
    }
  }
  std::vector<double> optimum() const {
    std::vector<double> x = a_;
    for (int k = 0; k < num_constraints(); ++k) {
      const double r = std::hypot(a_[2 * k], a_[2 * k + 1]);
      x[2 * k] /= r;
      x[2 * k + 1] /= r;
    }
    return x;
  }
  int num_constraints() const override { return num_variables() / 2; }
  void constraints(std::span<const double> x, std::span<double> c) override {
    for (int k = 0; k < num_constraints(); ++k) c[k] = x[2 * k] * x[2 * k] + x[2 * k + 1] * x[2 * k + 1] - 1.0;
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    for (size_t e = 0; e < js_.size(); ++e) v[e] = 2 * x[js_[e].col];
  }

 private:
  std::vector<SparsityEntry> js_;
};

// Two coupled rows: |x|^2 = 1 and sum x = s. The feasible set is a circle of centre (s/n) 1 and
// radius sqrt(1 - s^2/n) in the hyperplane; the optimum is the centre plus that radius times the
// direction of a's projection onto the hyperplane, away from the centre.
class SpherePlane : public DistanceEnergy {
 public:
  SpherePlane(std::vector<double> a, std::vector<double> x0, double s)
      : DistanceEnergy(std::move(a), std::move(x0), true), s_(s) {
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < num_variables(); ++i) js_.push_back({k, i});
  }
  std::vector<double> optimum() const {
    const int n = num_variables();
    const double mean_shift = (std::accumulate(a_.begin(), a_.end(), 0.0) - s_) / n;
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) d[i] = a_[i] - mean_shift - s_ / n;
    const double radius = std::sqrt(1.0 - s_ * s_ / n), dn = norm2(d);
    std::vector<double> x(n);
    for (int i = 0; i < n; ++i) x[i] = s_ / n + radius * d[i] / dn;
    return x;
  }
  int num_constraints() const override { return 2; }
  void constraints(std::span<const double> x, std::span<double> c) override {
    c[0] = -1.0;
    c[1] = -s_;
    for (size_t i = 0; i < a_.size(); ++i) {
      c[0] += x[i] * x[i];
      c[1] += x[i];
    }
  }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    const size_t n = a_.size();
    for (size_t i = 0; i < n; ++i) {
      v[i] = 2 * x[i];
      v[n + i] = 1.0;
    }
  }

 private:
  double s_;
  std::vector<SparsityEntry> js_;
};

// min x0 + x1 on the circle x0^2 + x1^2 = 2: optimum (-1, -1), multiplier 1/2. Not a least-squares
// energy. `nan_energy` makes the energy NaN everywhere.
class LinearOnCircle : public Problem {
 public:
  explicit LinearOnCircle(bool nan_energy = false) : nan_(nan_energy) {}
  int num_variables() const override { return 2; }
  int num_constraints() const override { return 1; }
  void start_point(std::span<double> x) const override {
    x[0] = 1.2;
    x[1] = -0.3;
  }
  double energy(std::span<const double> x) override {
    return nan_ ? std::numeric_limits<double>::quiet_NaN() : x[0] + x[1];
  }
  void gradient(std::span<const double>, std::span<double> g) override { g[0] = g[1] = 1.0; }
  void constraints(std::span<const double> x, std::span<double> c) override { c[0] = x[0] * x[0] + x[1] * x[1] - 2.0; }
  const std::vector<SparsityEntry>& jacobian_structure() const override { return js_; }
  void jacobian_values(std::span<const double> x, std::span<double> v) override {
    v[0] = 2 * x[0];
    v[1] = 2 * x[1];
  }

 private:
  bool nan_;
  std::vector<SparsityEntry> js_{{0, 0}, {0, 1}};
};

// Largest violation of the problem's constraint bounds at x.
inline double constraint_violation(Problem& p, const std::vector<double>& x) {
  const int m = p.num_constraints();
  std::vector<double> c(m), cl(m), cu(m);
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return max_violation(c, cl, cu);
}

// Largest entry of |a - b| (a and b of one size).
inline double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace iss::test
