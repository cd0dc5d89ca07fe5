#include "iss/planar_elastica_problem.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>

#include "iss/stages.hpp"

namespace iss {

namespace {

// One bending term K kappa^2 = 4 K u^2 / v^2 of the edge pair y = (a, c) in R^4 (a = e^{i-1}, c = e^i):
// u = a x c (2D cross product), v = e-bar^2 + a . c.
struct BendingTerm {
  double u = 0, v = 0;
  std::array<double, 4> du{}, dv{};
  BendingTerm(const std::array<double, 4>& y, double eb2) {
    u = y[0] * y[3] - y[1] * y[2];
    v = eb2 + y[0] * y[2] + y[1] * y[3];
    du = {y[3], -y[2], -y[1], y[0]};
    dv = {y[2], y[3], y[0], y[1]};
  }
  double kappa() const { return 2.0 * u / v; }
  // d kappa / dy = 2 (du / v - u dv / v^2)
  std::array<double, 4> kappa_gradient() const {
    std::array<double, 4> g{};
    for (int k = 0; k < 4; ++k) g[k] = 2.0 * (du[k] / v - u * dv[k] / (v * v));
    return g;
  }
  // Hessian of u^2 / v^2 (times 4 K outside):
  //   2/v^2 du du^T - 4u/v^3 (du dv^T + dv du^T) + 6u^2/v^4 dv dv^T + 2u/v^2 d2u - 2u^2/v^3 d2v,
  // d2u = [[0, J], [J^T, 0]] with J = [[0, 1], [-1, 0]], d2v = [[0, I], [I, 0]].
  std::array<std::array<double, 4>, 4> hessian_of_ratio() const {
    std::array<std::array<double, 4>, 4> H{};
    const double v2 = v * v, v3 = v2 * v, v4 = v3 * v;
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        H[a][b] = 2.0 / v2 * du[a] * du[b] - 4.0 * u / v3 * (du[a] * dv[b] + dv[a] * du[b]) +
                  6.0 * u * u / v4 * dv[a] * dv[b];
    const double su = 2.0 * u / v2, sv = -2.0 * u * u / v3;
    H[0][3] += su, H[3][0] += su, H[1][2] -= su, H[2][1] -= su;
    H[0][2] += sv, H[2][0] += sv, H[1][3] += sv, H[3][1] += sv;
    return H;
  }
};

// y = T z, z = (x_{i-1}, x_i, x_{i+1}) in R^6: a = x_i - x_{i-1}, c = x_{i+1} - x_i.
// T[k][l] for k in 0..3 (a1 a2 c1 c2), l in 0..5.
double transfer(int k, int l) {
  const int comp = k % 2, edge = k / 2;  // edge 0: a, 1: c
  const int vtx = l / 2, lcomp = l % 2;
  if (comp != lcomp) return 0.0;
  if (vtx == edge) return -1.0;
  if (vtx == edge + 1) return 1.0;
  return 0.0;
}

}  // namespace

PlanarElasticaProblem::PlanarElasticaProblem(const StrandSpec& spec, const BishopRod& rod,
                                             std::span<const double> q_start)
    : n_(rod.edges()),
      eb_(rod.parameters().rest_edge_length),
      stiffness_over_lbar_(rod.parameters().stiffness.B2 / rod.voronoi_length()),
      length_(rod.parameters().rest_edge_length * rod.edges()),
      energy_unit_stiffness_(std::max({rod.parameters().stiffness.B1, rod.parameters().stiffness.B2,
                                       rod.parameters().stiffness.beta})),
      origin_(spec.start),
      end_(spec.end) {
  if (static_cast<int>(q_start.size()) != rod.num_dofs())
    throw std::invalid_argument("PlanarElasticaProblem: the start does not match the rod");
  if (!(spec.span() > 0)) throw std::invalid_argument("PlanarElasticaProblem: the supports coincide");
  const Vec3 n0 = strand_plane_normal(spec);
  c_ = (spec.end - spec.start).normalized();
  w_ = c_.cross(n0);
  plane_coordinates(end_, end_p_, end_h_);
  x_start_.resize(num_variables());
  for (int i = 1; i < n_; ++i) {
    const Vec3 xi(q_start[3 * i], q_start[3 * i + 1], q_start[3 * i + 2]);
    plane_coordinates(xi, x_start_[var(i, 0)], x_start_[var(i, 1)]);
  }

  // Jacobian: row j (edge j) over the free coordinates of vertices j, j + 1.
  for (int j = 0; j < n_; ++j)
    for (int i : {j, j + 1})
      for (int k = 0; k < 2; ++k)
        if (var(i, k) >= 0) jac_structure_.push_back({j, var(i, k)});
  // Residual Jacobian: row i - 1 (vertex i) over vertices i - 1, i, i + 1.
  for (int i = 1; i < n_; ++i)
    for (int v = i - 1; v <= i + 1; ++v)
      for (int k = 0; k < 2; ++k)
        if (var(v, k) >= 0) res_structure_.push_back({i - 1, var(v, k)});
  // Hessian (lower triangle): the union of the energy stencils and the constraint pairs.
  std::map<std::pair<int, int>, int> slot;
  auto slot_of = [&](int a, int b) {
    if (a < 0 || b < 0) return -1;
    const auto key = std::make_pair(std::max(a, b), std::min(a, b));
    const auto it = slot.find(key);
    if (it != slot.end()) return it->second;
    const int s = static_cast<int>(slot.size());
    slot.emplace(key, s);
    return s;
  };
  auto local_var = [&](int first_vertex, int l) { return var(first_vertex + l / 2, l % 2); };
  energy_slot_.resize(n_ + 1);
  for (int i = 1; i < n_; ++i) {
    energy_slot_[i].assign(36, -1);
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b <= a; ++b) energy_slot_[i][6 * a + b] = slot_of(local_var(i - 1, a), local_var(i - 1, b));
  }
  constraint_slot_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    constraint_slot_[j].assign(16, -1);
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b <= a; ++b) constraint_slot_[j][4 * a + b] = slot_of(local_var(j, a), local_var(j, b));
  }
  hess_structure_.resize(slot.size());
  for (const auto& [key, s] : slot) hess_structure_[s] = {key.first, key.second};
}

void PlanarElasticaProblem::plane_coordinates(const Vec3& point, double& p, double& h) const {
  const Vec3 d = point - origin_;
  p = d.dot(c_);
  h = d.dot(w_);
}

void PlanarElasticaProblem::vertex(std::span<const double> x, int i, double& p, double& h) const {
  if (i <= 0) {
    p = h = 0.0;
  } else if (i >= n_) {
    p = end_p_, h = end_h_;
  } else {
    p = x[var(i, 0)], h = x[var(i, 1)];
  }
}

void PlanarElasticaProblem::start_point(std::span<double> x) const { std::copy(x_start_.begin(), x_start_.end(), x.begin()); }

namespace {
std::array<double, 4> edge_pair(const std::array<double, 6>& z) {
  return {z[2] - z[0], z[3] - z[1], z[4] - z[2], z[5] - z[3]};
}
}  // namespace

double PlanarElasticaProblem::energy(std::span<const double> x) {
  double E = 0.0;
  for (int i = 1; i < n_; ++i) {
    std::array<double, 6> z{};
    for (int v = 0; v < 3; ++v) vertex(x, i - 1 + v, z[2 * v], z[2 * v + 1]);
    const BendingTerm t(edge_pair(z), eb_ * eb_);
    E += stiffness_over_lbar_ * t.kappa() * t.kappa();
  }
  return E;
}

void PlanarElasticaProblem::gradient(std::span<const double> x, std::span<double> g) {
  std::fill(g.begin(), g.end(), 0.0);
  for (int i = 1; i < n_; ++i) {
    std::array<double, 6> z{};
    for (int v = 0; v < 3; ++v) vertex(x, i - 1 + v, z[2 * v], z[2 * v + 1]);
    const BendingTerm t(edge_pair(z), eb_ * eb_);
    const auto dk = t.kappa_gradient();
    const double s = 2.0 * stiffness_over_lbar_ * t.kappa();  // d(K kappa^2) = 2 K kappa dkappa
    for (int l = 0; l < 6; ++l) {
      const int col = var(i - 1 + l / 2, l % 2);
      if (col < 0) continue;
      double gl = 0;
      for (int k = 0; k < 4; ++k) gl += transfer(k, l) * dk[k];
      g[col] += s * gl;
    }
  }
}

void PlanarElasticaProblem::constraints(std::span<const double> x, std::span<double> c) {
  for (int j = 0; j < n_; ++j) {
    double p0, h0, p1, h1;
    vertex(x, j, p0, h0);
    vertex(x, j + 1, p1, h1);
    c[j] = std::hypot(p1 - p0, h1 - h0) - eb_;
  }
}

void PlanarElasticaProblem::jacobian_values(std::span<const double> x, std::span<double> values) {
  size_t e = 0;
  for (int j = 0; j < n_; ++j) {
    double p0, h0, p1, h1;
    vertex(x, j, p0, h0);
    vertex(x, j + 1, p1, h1);
    const double len = std::hypot(p1 - p0, h1 - h0);
    const double t[2] = {(p1 - p0) / len, (h1 - h0) / len};
    for (int i : {j, j + 1})
      for (int k = 0; k < 2; ++k)
        if (var(i, k) >= 0) values[e++] = (i == j ? -1.0 : 1.0) * t[k];
  }
}

void PlanarElasticaProblem::hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                                           std::span<double> values) {
  std::fill(values.begin(), values.end(), 0.0);
  if (obj_factor != 0.0) {
    for (int i = 1; i < n_; ++i) {
      std::array<double, 6> z{};
      for (int v = 0; v < 3; ++v) vertex(x, i - 1 + v, z[2 * v], z[2 * v + 1]);
      const BendingTerm t(edge_pair(z), eb_ * eb_);
      const auto Hy = t.hessian_of_ratio();
      const double s = obj_factor * 4.0 * stiffness_over_lbar_;
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b <= a; ++b) {
          const int sl = energy_slot_[i][6 * a + b];
          if (sl < 0) continue;
          double h = 0;
          for (int k = 0; k < 4; ++k) {
            const double tka = transfer(k, a);
            if (tka == 0) continue;
            for (int m = 0; m < 4; ++m) h += tka * Hy[k][m] * transfer(m, b);
          }
          values[sl] += s * h;
        }
    }
  }
  // lambda_j (|e| - e-bar): Hessian of |e| is P = (I - t t^T) / |e|, in (x_j, x_{j+1}): [[P, -P], [-P, P]].
  for (int j = 0; j < n_; ++j) {
    if (lambda[j] == 0.0) continue;
    double p0, h0, p1, h1;
    vertex(x, j, p0, h0);
    vertex(x, j + 1, p1, h1);
    const double len = std::hypot(p1 - p0, h1 - h0);
    const double t[2] = {(p1 - p0) / len, (h1 - h0) / len};
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b <= a; ++b) {
        const int sl = constraint_slot_[j][4 * a + b];
        if (sl < 0) continue;
        const int ca = a % 2, cb = b % 2;
        const double P = ((ca == cb ? 1.0 : 0.0) - t[ca] * t[cb]) / len;
        values[sl] += lambda[j] * ((a / 2 == b / 2) ? P : -P);
      }
  }
}

bool PlanarElasticaProblem::scaling(double& objective, std::span<double> variables, std::span<double> constraints) const {
  const double B = energy_unit_stiffness_;
  if (!(length_ > 0) || !(B > 0) || !std::isfinite(length_) || !std::isfinite(B)) return false;
  objective = length_ / B;
  std::fill(variables.begin(), variables.end(), 1.0 / length_);
  std::fill(constraints.begin(), constraints.end(), 1.0 / length_);
  return true;
}

void PlanarElasticaProblem::energy_residuals(std::span<const double> x, std::span<double> r) {
  const double s = std::sqrt(2.0 * stiffness_over_lbar_);
  for (int i = 1; i < n_; ++i) {
    std::array<double, 6> z{};
    for (int v = 0; v < 3; ++v) vertex(x, i - 1 + v, z[2 * v], z[2 * v + 1]);
    r[i - 1] = s * BendingTerm(edge_pair(z), eb_ * eb_).kappa();
  }
}

void PlanarElasticaProblem::energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) {
  const double s = std::sqrt(2.0 * stiffness_over_lbar_);
  size_t e = 0;
  for (int i = 1; i < n_; ++i) {
    std::array<double, 6> z{};
    for (int v = 0; v < 3; ++v) vertex(x, i - 1 + v, z[2 * v], z[2 * v + 1]);
    const auto dk = BendingTerm(edge_pair(z), eb_ * eb_).kappa_gradient();
    for (int l = 0; l < 6; ++l) {
      if (var(i - 1 + l / 2, l % 2) < 0) continue;
      double gl = 0;
      for (int k = 0; k < 4; ++k) gl += transfer(k, l) * dk[k];
      values[e++] = s * gl;
    }
  }
}

std::vector<double> PlanarElasticaProblem::bishop_point(std::span<const double> x) const {
  std::vector<double> q(3 * (n_ + 1) + n_, 0.0);
  for (int i = 0; i <= n_; ++i) {
    Vec3 xi;
    if (i == 0) xi = origin_;
    else if (i == n_) xi = end_;
    else xi = origin_ + x[var(i, 0)] * c_ + x[var(i, 1)] * w_;
    for (int r = 0; r < 3; ++r) q[3 * i + r] = xi[r];
  }
  return q;  // theta = 0: m1 = n0 along the whole planar strand
}

}  // namespace iss
