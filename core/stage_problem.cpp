#include "iss/stage_problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace iss {

namespace {
// Columns of residual row k of a rod (strand-local DOFs), in a fixed order.
std::vector<int> residual_columns(const BishopRod& rod, int k) {
  const int i = k / 5 + 1, sub = k % 5;
  std::vector<int> cols;
  if (sub == 4) return {rod.theta_dof(i - 1), rod.theta_dof(i)};
  const int j = i - 1 + sub / 2;
  for (int v = 0; v <= i + 1; ++v)
    for (int r = 0; r < 3; ++r) cols.push_back(3 * v + r);
  cols.push_back(rod.theta_dof(j));
  return cols;
}
}  // namespace

int rod_residual_count(const BishopRod& rod) { return 5 * (rod.edges() - 1); }

void rod_residuals(const BishopRod& rod, const RodState& s, std::span<double> r) {
  const auto& k = rod.parameters().stiffness;
  const double l = rod.voronoi_length();
  const double s1 = std::sqrt(k.B1 / l), s2 = std::sqrt(k.B2 / l), st = std::sqrt(2.0 * k.beta / l);
  for (int i = 1; i < rod.edges(); ++i) {
    double* ri = r.data() + 5 * (i - 1);
    for (int jj = 0; jj < 2; ++jj) {
      const int j = i - 1 + jj;
      ri[2 * jj] = s1 * s.kb[i].dot(s.m2[j]);
      ri[2 * jj + 1] = -s2 * s.kb[i].dot(s.m1[j]);
    }
    ri[4] = st * (s.theta[i] - s.theta[i - 1]);
  }
}

void rod_residual_jacobian_dense(const BishopRod& rod, const RodState& s, std::vector<double>& J) {
  const int nd = rod.num_dofs(), rows = rod_residual_count(rod);
  const auto& k = rod.parameters().stiffness;
  const double l = rod.voronoi_length();
  const double eb2 = rod.parameters().rest_edge_length * rod.parameters().rest_edge_length;
  const double s1 = std::sqrt(k.B1 / l), s2 = std::sqrt(k.B2 / l), st = std::sqrt(2.0 * k.beta / l);
  J.assign(static_cast<size_t>(rows) * nd, 0.0);
  for (int i = 1; i < rod.edges(); ++i) {
    const Vec3& a = s.e[i - 1];
    const Vec3& c = s.e[i];
    const Vec3& kb = s.kb[i];
    const double d = eb2 + a.dot(c);
    for (int jj = 0; jj < 2; ++jj) {
      const int j = i - 1 + jj;
      for (int comp = 0; comp < 2; ++comp) {
        // h = w . kb with w = m2 (omega_1) or -m1 (omega_2); the frame part via the functional.
        const Vec3 w = comp == 0 ? s.m2[j] : Vec3(-s.m1[j]);
        const double scale = comp == 0 ? s1 : s2;
        std::span<double> row(J.data() + static_cast<size_t>(5 * (i - 1) + 2 * jj + comp) * nd, nd);
        const double kw = kb.dot(w);
        const Vec3 ha = (2.0 * c.cross(w) - kw * c) / d;
        const Vec3 hc = (2.0 * w.cross(a) - kw * a) / d;
        for (int r = 0; r < 3; ++r) {
          row[3 * (i - 1) + r] -= scale * ha[r];
          row[3 * i + r] += scale * (ha[r] - hc[r]);
          row[3 * (i + 1) + r] += scale * hc[r];
        }
        if (comp == 0)
          add_frame_functional_gradient(rod, s, j, Vec3::Zero(), kb, Vec3::Zero(), scale, row);
        else
          add_frame_functional_gradient(rod, s, j, -kb, Vec3::Zero(), Vec3::Zero(), scale, row);
      }
    }
    double* rt = J.data() + static_cast<size_t>(5 * (i - 1) + 4) * nd;
    rt[rod.theta_dof(i)] = st;
    rt[rod.theta_dof(i - 1)] = -st;
  }
}

StageProblem::StageProblem(RodSystem system, std::vector<double> q_fixed, std::vector<double> q_start,
                           std::vector<bool> fixed, ConstraintSet constraints)
    : system_(std::move(system)),
      q_fixed_(std::move(q_fixed)),
      q_start_(std::move(q_start)),
      fixed_(std::move(fixed)),
      constraints_(std::move(constraints)) {
  const int N = system_.num_dofs;
  if (static_cast<int>(q_fixed_.size()) != N || static_cast<int>(q_start_.size()) != N ||
      static_cast<int>(fixed_.size()) != N)
    throw std::invalid_argument("StageProblem: vectors do not match the system size");
  reduced_.assign(N, -1);
  for (int k = 0; k < N; ++k)
    if (!fixed_[k]) {
      reduced_[k] = static_cast<int>(free_.size());
      free_.push_back(k);
    }
  constraints_.finalize(system_);
  const auto& S = constraints_.structure();
  for (size_t e = 0; e < S.size(); ++e)
    if (reduced_[S[e].col] >= 0) {
      jac_structure_.push_back({S[e].row, reduced_[S[e].col]});
      jac_keep_.push_back(static_cast<int>(e));
    }
  jac_full_.resize(S.size());
  for (const auto& rod : system_.rods) num_residuals_ += rod_residual_count(rod);
  q_ = q_fixed_;
}

const std::vector<SparsityEntry>& StageProblem::energy_residual_jacobian_structure() const {
  if (!res_structure_built_) {
    int row = 0;
    for (size_t r = 0; r < system_.rods.size(); ++r) {
      const auto& rod = system_.rods[r];
      for (int k = 0; k < rod_residual_count(rod); ++k)
        for (int c : residual_columns(rod, k)) {
          const int red = reduced_[system_.offset[r] + c];
          if (red >= 0) res_structure_.push_back({row + k, red});
        }
      row += rod_residual_count(rod);
    }
    res_structure_built_ = true;
  }
  return res_structure_;
}

std::vector<double> StageProblem::full_point(std::span<const double> x) const {
  std::vector<double> q = q_fixed_;
  for (size_t i = 0; i < free_.size(); ++i) q[free_[i]] = x[i];
  return q;
}

std::vector<double> StageProblem::reduced_point(std::span<const double> q) const {
  std::vector<double> x(free_.size());
  for (size_t i = 0; i < free_.size(); ++i) x[i] = q[free_[i]];
  return x;
}

double StageProblem::fixed_dof_deviation(std::span<const double> q) const {
  double d = 0.0;
  for (size_t k = 0; k < fixed_.size(); ++k)
    if (fixed_[k]) d = std::max(d, std::abs(q[k] - q_fixed_[k]));
  return d;
}

void StageProblem::start_point(std::span<double> x) const {
  for (size_t i = 0; i < free_.size(); ++i) x[i] = q_start_[free_[i]];
}

const SystemState& StageProblem::state(std::span<const double> x) {
  if (cache_valid_ && std::equal(x.begin(), x.end(), cached_x_.begin(), cached_x_.end())) return state_;
  cached_x_.assign(x.begin(), x.end());
  for (size_t i = 0; i < free_.size(); ++i) q_[free_[i]] = x[i];
  evaluate_state(system_, q_, state_);
  cache_valid_ = true;
  return state_;
}

double StageProblem::energy(std::span<const double> x) {
  const auto& s = state(x);
  double E = 0.0;
  for (size_t r = 0; r < system_.rods.size(); ++r) E += iss::energy(system_.rods[r], s.rods[r]).total();
  return E;
}

std::vector<RodEnergy> StageProblem::rod_energies(std::span<const double> x) {
  const auto& s = state(x);
  std::vector<RodEnergy> out;
  for (size_t r = 0; r < system_.rods.size(); ++r) out.push_back(iss::energy(system_.rods[r], s.rods[r]));
  return out;
}

void StageProblem::gradient(std::span<const double> x, std::span<double> g) {
  const auto& s = state(x);
  std::vector<double> gr;
  for (size_t r = 0; r < system_.rods.size(); ++r) {
    const auto& rod = system_.rods[r];
    gr.resize(rod.num_dofs());
    energy_and_gradient(rod, s.rods[r], gr);
    for (int k = 0; k < rod.num_dofs(); ++k) {
      const int red = reduced_[system_.offset[r] + k];
      if (red >= 0) g[red] = gr[k];
    }
  }
}

void StageProblem::constraints(std::span<const double> x, std::span<double> c) {
  constraints_.evaluate(system_, state(x), c);
}

void StageProblem::jacobian_values(std::span<const double> x, std::span<double> values) {
  constraints_.jacobian(system_, state(x), jac_full_);
  for (size_t e = 0; e < jac_keep_.size(); ++e) values[e] = jac_full_[jac_keep_[e]];
}

void StageProblem::energy_residuals(std::span<const double> x, std::span<double> r) {
  const auto& s = state(x);
  int row = 0;
  for (size_t k = 0; k < system_.rods.size(); ++k) {
    const int m = rod_residual_count(system_.rods[k]);
    rod_residuals(system_.rods[k], s.rods[k], r.subspan(row, m));
    row += m;
  }
}

void StageProblem::energy_residual_jacobian_values(std::span<const double> x, std::span<double> values) {
  const auto& s = state(x);
  std::vector<double> J;
  size_t out = 0;
  for (size_t r = 0; r < system_.rods.size(); ++r) {
    const auto& rod = system_.rods[r];
    rod_residual_jacobian_dense(rod, s.rods[r], J);
    for (int k = 0; k < rod_residual_count(rod); ++k)
      for (int c : residual_columns(rod, k))
        if (reduced_[system_.offset[r] + c] >= 0) values[out++] = J[static_cast<size_t>(k) * rod.num_dofs() + c];
  }
}

bool StageProblem::scaling(double& objective, std::span<double> variables, std::span<double> constraints) const {
  if (system_.rods.empty()) return false;
  double L = 0.0, B = 0.0;
  for (const auto& rod : system_.rods) {
    const auto& p = rod.parameters();
    L += p.rest_edge_length * p.edges;
    B = std::max({B, p.stiffness.B1, p.stiffness.B2, p.stiffness.beta});
  }
  L /= static_cast<double>(system_.rods.size());
  if (!(L > 0) || !(B > 0) || !std::isfinite(L) || !std::isfinite(B)) return false;
  objective = L / B;
  size_t r = 0;
  for (size_t i = 0; i < free_.size(); ++i) {
    const int d = free_[i];
    while (r + 1 < system_.rods.size() && d >= system_.offset[r + 1]) ++r;
    const int local = d - system_.offset[r];
    variables[i] = local < 3 * system_.rods[r].num_vertices() ? 1.0 / L : 1.0;
  }
  const auto& blocks = constraints_.blocks();
  const auto& row_block = constraints_.row_block();
  for (int k = 0; k < constraints_.rows(); ++k)
    constraints[k] = blocks[row_block[k]]->unit() == ConstraintUnit::Metre ? 1.0 / L : 1.0;
  return true;
}

}  // namespace iss
