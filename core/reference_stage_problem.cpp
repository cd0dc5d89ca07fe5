#include "iss/reference_stage_problem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace iss {

namespace {
long long key(int r, int c) { return (static_cast<long long>(r) << 32) | static_cast<unsigned>(c); }
}  // namespace

template <class F>
void ReferenceStageProblem::for_each_constraint(const std::vector<double>& q, ConstraintOrder order, F&& f) const {
  for (size_t k = 0; k < desc_.size(); ++k) {
    const auto& d = desc_[k];
    const auto& rod = rods_[d.rod];
    const auto qa = rod_q(q, d.rod);
    switch (d.kind) {
      case ConstraintKind::EdgeLength: f(k, edge_length(rod, qa, d.index, d.value, order)); break;
      case ConstraintKind::Plane: f(k, plane(rod, qa, d.index, d.vector, order)); break;
      case ConstraintKind::EndFrameAlignment: f(k, end_frame_alignment(rod, qa, d.index, d.vector, order)); break;
      case ConstraintKind::OverlapPaper:
        f(k, overlap_paper(rod, qa, d.top_vertex, rod_q(q, d.bottom_rod), d.bottom_vertex, d.offset, order));
        break;
      case ConstraintKind::OverlapVector:
        f(k, overlap_vector(rod, qa, d.top_vertex, rod_q(q, d.bottom_rod), d.bottom_vertex, d.offset, order));
        break;
      case ConstraintKind::InterpolatedOverlapPaper:
        f(k, interpolated_overlap_paper(rod, qa, d.top_sigma, rods_[d.bottom_rod], rod_q(q, d.bottom_rod),
                                        d.bottom_sigma, d.offset, order));
        break;
      case ConstraintKind::InterpolatedOverlapVector:
        f(k, interpolated_overlap_vector(rod, qa, d.top_sigma, rods_[d.bottom_rod], rod_q(q, d.bottom_rod),
                                         d.bottom_sigma, d.offset, order));
        break;
      case ConstraintKind::FixedVertex:
        throw std::logic_error("ReferenceStageProblem: fixed vertices are eliminated, not constrained");
    }
  }
}

ReferenceStageProblem::ReferenceStageProblem(const StageProblem& bishop) {
  const RodSystem& sys = bishop.system();
  q_fixed_ = bishop.fixed_values();
  std::vector<double> x0(bishop.num_variables());
  bishop.start_point(x0);
  q_start_ = bishop.full_point(x0);
  // Frames at the start: t-hat = t, a-hat = u (Bishop), so the angles are the Bishop ones there.
  SystemState st;
  evaluate_state(sys, q_start_, st);
  for (size_t r = 0; r < sys.rods.size(); ++r) {
    rods_.emplace_back(sys.rods[r].parameters(), reference_frames_from_bishop(st.rods[r]));
    bishop_rods_.push_back(sys.rods[r]);
    offset_.push_back(sys.offset[r]);
  }
  // Free DOFs: the same as the Bishop stage's.
  free_ = bishop.free_dofs();
  reduced_ = bishop.reduced_index();
  for (const auto& b : bishop.constraint_set().blocks()) desc_.push_back(b->describe());

  // Structures. The energy entries come first, in the rods' order; the rods own disjoint DOFs, so
  // they are unique and (reduced_ being increasing) normally sorted by (row, col): constraint entries
  // find them by binary search. Only the few entries no stencil has (pairs of strands an overlap
  // couples) go into a hash map.
  size_t energy_entries = 0;
  for (const auto& rod : rods_) energy_entries += rod.hessian_structure().size();
  hess_energy_slot_.reserve(energy_entries);
  hess_structure_.reserve(energy_entries);
  for (size_t r = 0; r < rods_.size(); ++r)
    for (const auto& e : rods_[r].hessian_structure()) {
      const int a = reduced_[offset_[r] + e.row], b = reduced_[offset_[r] + e.col];
      if (a < 0 || b < 0) {
        hess_energy_slot_.push_back(-1);
      } else {
        hess_energy_slot_.push_back(static_cast<int>(hess_structure_.size()));
        hess_structure_.push_back({std::max(a, b), std::min(a, b)});
      }
    }
  auto before = [](const SparsityEntry& u, const SparsityEntry& v) {
    return u.row < v.row || (u.row == v.row && u.col < v.col);
  };
  std::vector<int> energy_order(hess_structure_.size());  // energy slots sorted by (row, col)
  std::iota(energy_order.begin(), energy_order.end(), 0);
  if (!std::is_sorted(hess_structure_.begin(), hess_structure_.end(), before))
    std::sort(energy_order.begin(), energy_order.end(),
              [&](int u, int v) { return before(hess_structure_[u], hess_structure_[v]); });
  // The columns of the sorted energy entries and where each row's begin, so that a lookup searches
  // one row's few entries instead of the whole structure; entry k's slot is energy_order[k].
  const size_t free_count = free_.size();
  std::vector<int> row_begin(free_count + 1, 0), row_cols(energy_order.size());
  for (const int u : energy_order) ++row_begin[static_cast<size_t>(hess_structure_[u].row) + 1];
  for (size_t r = 0; r < free_count; ++r) row_begin[r + 1] += row_begin[r];
  for (size_t k = 0; k < energy_order.size(); ++k) row_cols[k] = hess_structure_[energy_order[k]].col;
  std::unordered_map<long long, int> extra;
  auto hslot = [&](int gi, int gj) {
    const int a = reduced_[gi], b = reduced_[gj];
    if (a < 0 || b < 0) return -1;
    const SparsityEntry want{std::max(a, b), std::min(a, b)};
    const auto first = row_cols.begin() + row_begin[want.row], last = row_cols.begin() + row_begin[want.row + 1];
    const auto it = std::lower_bound(first, last, want.col);
    if (it != last && *it == want.col) return energy_order[static_cast<size_t>(it - row_cols.begin())];
    auto [pos, fresh] = extra.try_emplace(key(want.row, want.col), static_cast<int>(hess_structure_.size()));
    if (fresh) hess_structure_.push_back(want);
    return pos->second;
  };
  rows_ = 0;
  for_each_constraint(q_start_, ConstraintOrder::Value, [&](size_t k, const auto& lc) {
    const auto& d = desc_[k];
    auto global = [&](const LocalDof& ld) { return offset_[ld.strand == 0 ? d.rod : d.bottom_rod] + ld.index; };
    for (int row = 0; row < lc.rows; ++row) {
      for (int a = 0; a < lc.size; ++a) {
        const int red = reduced_[global(lc.dofs[a])];
        if (red >= 0) {
          jac_slot_.push_back(static_cast<int>(jac_structure_.size()));
          jac_structure_.push_back({rows_ + row, red});
        } else {
          jac_slot_.push_back(-1);
        }
      }
      for (int a = 0; a < lc.size; ++a)
        for (int b = 0; b <= a; ++b) hess_con_slot_.push_back(hslot(global(lc.dofs[a]), global(lc.dofs[b])));
    }
    rows_ += lc.rows;
  });
  if (rows_ != bishop.num_constraints())
    throw std::logic_error("ReferenceStageProblem: constraint rows differ from the Bishop stage");
  variable_scales_.resize(free_.size());
  constraint_scales_.resize(static_cast<size_t>(rows_));
  has_scales_ = bishop.scaling(objective_scale_, variable_scales_, constraint_scales_);
}

std::vector<double> ReferenceStageProblem::full(std::span<const double> x) const {
  std::vector<double> q = q_fixed_;
  for (size_t i = 0; i < free_.size(); ++i) q[free_[i]] = x[i];
  return q;
}

const std::vector<double>& ReferenceStageProblem::full_buffer(std::span<const double> x) const {
  // Per thread, so that no evaluation allocates once the buffer has its size.
  thread_local std::vector<double> q;
  q.assign(q_fixed_.begin(), q_fixed_.end());
  for (size_t i = 0; i < free_.size(); ++i) q[free_[i]] = x[i];
  return q;
}

void ReferenceStageProblem::start_point(std::span<double> x) const {
  for (size_t i = 0; i < free_.size(); ++i) x[i] = q_start_[free_[i]];
}

double ReferenceStageProblem::energy(std::span<const double> x) {
  const auto& q = full_buffer(x);
  double E = 0;
  for (size_t r = 0; r < rods_.size(); ++r) E += iss::energy(rods_[r], rod_q(q, static_cast<int>(r))).total();
  return E;
}

void ReferenceStageProblem::gradient(std::span<const double> x, std::span<double> g) {
  const auto& q = full_buffer(x);
  thread_local std::vector<double> gr;
  for (size_t r = 0; r < rods_.size(); ++r) {
    gr.resize(rods_[r].num_dofs());
    energy_and_gradient(rods_[r], rod_q(q, static_cast<int>(r)), gr);
    for (size_t k = 0; k < gr.size(); ++k) {
      const int red = reduced_[offset_[r] + k];
      if (red >= 0) g[red] = gr[k];
    }
  }
}

bool ReferenceStageProblem::gradient_term_magnitudes(std::span<const double> x, std::span<double> magnitudes) {
  const auto& q = full_buffer(x);
  thread_local std::vector<double> gr, tr;
  for (size_t r = 0; r < rods_.size(); ++r) {
    gr.resize(rods_[r].num_dofs());
    tr.resize(rods_[r].num_dofs());
    energy_and_gradient(rods_[r], rod_q(q, static_cast<int>(r)), gr, tr);
    for (size_t k = 0; k < tr.size(); ++k) {
      const int red = reduced_[offset_[r] + k];
      if (red >= 0) magnitudes[red] = tr[k];
    }
  }
  return true;
}

bool ReferenceStageProblem::representation_rounding(std::span<const double> x, std::span<double> rounding) {
  // Vertices are stored rounded to eps |x|, angles through unit directors to about eps.
  constexpr double eps = std::numeric_limits<double>::epsilon();
  for (size_t i = 0; i < free_.size(); ++i) rounding[i] = eps * std::max(std::abs(x[i]), 1e-300);
  for (size_t r = 0; r < rods_.size(); ++r)
    for (int j = 0; j < rods_[r].edges(); ++j) {
      const int red = reduced_[offset_[r] + rods_[r].theta_dof(j)];
      if (red >= 0) rounding[red] = eps * std::max(1.0, std::abs(x[red]));
    }
  return true;
}

void ReferenceStageProblem::constraints(std::span<const double> x, std::span<double> c) {
  const auto& q = full_buffer(x);
  int row = 0;
  for_each_constraint(q, ConstraintOrder::Value, [&](size_t, const auto& lc) {
    for (int r = 0; r < lc.rows; ++r) c[row + r] = lc.value[r];
    row += lc.rows;
  });
}

void ReferenceStageProblem::jacobian_values(std::span<const double> x, std::span<double> values) {
  const auto& q = full_buffer(x);
  size_t s = 0;
  for_each_constraint(q, ConstraintOrder::Gradient, [&](size_t, const auto& lc) {
    for (int r = 0; r < lc.rows; ++r)
      for (int a = 0; a < lc.size; ++a, ++s)
        if (jac_slot_[s] >= 0) values[jac_slot_[s]] = lc.gradient(r, a);
  });
}

void ReferenceStageProblem::hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                                           std::span<double> values) {
  // Only the energy Hessian is computed (add_energy_hessian), straight into its slots.
  const auto& q = full_buffer(x);
  std::fill(values.begin(), values.end(), 0.0);
  size_t s = 0;
  for (size_t r = 0; r < rods_.size(); ++r) {
    const size_t m = rods_[r].hessian_structure().size();
    add_energy_hessian(rods_[r], rod_q(q, static_cast<int>(r)), obj_factor,
                       std::span<const int>(hess_energy_slot_).subspan(s, m), values);
    s += m;
  }
  size_t h = 0;
  int row = 0;
  for_each_constraint(q, ConstraintOrder::Hessian, [&](size_t, const auto& lc) {
    for (int r = 0; r < lc.rows; ++r) {
      const double l = lambda[row + r];
      for (int a = 0; a < lc.size; ++a)
        for (int b = 0; b <= a; ++b, ++h)
          if (hess_con_slot_[h] >= 0) values[hess_con_slot_[h]] += l * lc.hessian[r](a, b);
    }
    row += lc.rows;
  });
}

std::vector<double> ReferenceStageProblem::bishop_full_point(std::span<const double> x) const {
  const auto q = full(x);
  std::vector<double> out;
  for (size_t r = 0; r < rods_.size(); ++r) {
    const auto g = strand_geometry(rods_[r], rod_q(q, static_cast<int>(r)));
    const auto qb = bishop_dofs_from_geometry(bishop_rods_[r], g.vertices, g.directors);
    out.insert(out.end(), qb.begin(), qb.end());
  }
  return out;
}

bool ReferenceStageProblem::scaling(double& objective, std::span<double> variables,
                                    std::span<double> constraints) const {
  // Rows and variables are the Bishop stage's, in its order: its scales, kept at construction.
  if (!has_scales_) return false;
  objective = objective_scale_;
  std::copy(variable_scales_.begin(), variable_scales_.end(), variables.begin());
  std::copy(constraint_scales_.begin(), constraint_scales_.end(), constraints.begin());
  return true;
}

}  // namespace iss
