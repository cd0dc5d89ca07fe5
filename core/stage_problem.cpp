#include "iss/stage_problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "iss/jets.hpp"
#include "iss/support_stencil.hpp"

namespace iss {

namespace {

int interior_residual_count(const BishopRod& rod) { return 5 * (rod.edges() - 1); }

// The supports a rod is clamped to, in the order of their residual rows (after the interior ones).
std::vector<StrandEnd> supports_of(const BishopRod& rod) {
  std::vector<StrandEnd> out;
  for (StrandEnd end : {StrandEnd::Start, StrandEnd::End})
    if (rod.parameters().support(end)) out.push_back(end);
  return out;
}

// A support stencil's residual rows (support_stencil.hpp) depend on its end edge's vector and frame:
// edge 0's frame on x_0, x_1 and theta^0; edge n-1's on every vertex (the holonomy) and theta^{n-1}.
std::vector<int> support_columns(const BishopRod& rod, StrandEnd end) {
  const int j = end == StrandEnd::Start ? 0 : rod.edges() - 1;
  std::vector<int> cols;
  for (int c = 0; c < 3 * (j + 2); ++c) cols.push_back(c);
  cols.push_back(rod.theta_dof(j));
  return cols;
}

// Columns of residual row k of a rod (strand-local DOFs), in a fixed order.
std::vector<int> residual_columns(const BishopRod& rod, int k) {
  if (k >= interior_residual_count(rod))
    return support_columns(rod, supports_of(rod)[(k - interior_residual_count(rod)) / refrod::kSupportResiduals]);
  const int i = k / 5 + 1, sub = k % 5;
  std::vector<int> cols;
  if (sub == 4) return {rod.theta_dof(i - 1), rod.theta_dof(i)};
  const int j = i - 1 + sub / 2;
  for (int v = 0; v <= i + 1; ++v)
    for (int r = 0; r < 3; ++r) cols.push_back(3 * v + r);
  cols.push_back(rod.theta_dof(j));
  return cols;
}
// The support stencils' residuals of a rod, and with J non-empty their dense Jacobian rows
// (row-major, num_dofs columns) through the end edge's vector and frame, as the energy's gradient.
void support_residuals(const BishopRod& rod, const RodState& s, std::span<double> r, double* J) {
  using refrod::V3;
  using refrod::ad::Jet1;
  using refrod::ad::seed;
  const auto& p = rod.parameters();
  const int nd = rod.num_dofs();
  int row = 0;
  for (StrandEnd end : supports_of(rod)) {
    const int j = end == StrandEnd::Start ? 0 : rod.edges() - 1;
    V3<Jet1<9>> e, m1, m2;
    for (int c = 0; c < 3; ++c) {
      e[c] = seed<Jet1, 9>(s.e[j][c], c);
      m1[c] = seed<Jet1, 9>(s.m1[j][c], 3 + c);
      m2[c] = seed<Jet1, 9>(s.m2[j][c], 6 + c);
    }
    const Jet1<9> len = sqrt(dot(e, e));
    const auto w = refrod::support_strains(e, e * (1.0 / len), m1, m2, *p.support(end), end, p.rest_edge_length);
    const auto res = refrod::support_residuals(w, p.rest_edge_length, p.stiffness);
    for (int k = 0; k < refrod::kSupportResiduals; ++k, ++row) {
      r[row] = res[k].v;
      if (!J) continue;
      std::span<double> out(J + static_cast<size_t>(row) * nd, nd);
      for (int c = 0; c < 3; ++c) {
        out[3 * (j + 1) + c] += res[k].g[c];
        out[3 * j + c] -= res[k].g[c];
      }
      add_frame_functional_gradient(rod, s, j, res[k].g.segment<3>(3), res[k].g.segment<3>(6), Vec3::Zero(), 1.0, out);
    }
  }
}

}  // namespace

int rod_residual_count(const BishopRod& rod) {
  return interior_residual_count(rod) + refrod::kSupportResiduals * static_cast<int>(supports_of(rod).size());
}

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
  const int m = interior_residual_count(rod);
  support_residuals(rod, s, r.subspan(m), nullptr);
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
  const int m = interior_residual_count(rod);
  std::vector<double> r(static_cast<size_t>(rows - m));
  support_residuals(rod, s, r, J.data() + static_cast<size_t>(m) * nd);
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
