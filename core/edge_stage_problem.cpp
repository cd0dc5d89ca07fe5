#include "iss/edge_stage_problem.hpp"

#include "iss/overlap_kernels.hpp"
#include "sparsity_slots.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace iss {

namespace {

Vec3 edge_of(const std::vector<double>& qe, int j) { return Vec3(qe[3 * j], qe[3 * j + 1], qe[3 * j + 2]); }

// Records every call's entry: (row, variable) of the Jacobian, (variable, variable) of the Hessian's
// lower triangle, a negative column where a fixed variable is involved. assign_first_call_slots
// turns them into the structures and each call's slot.
struct StructureSink {
  std::vector<SparsityEntry> jac_calls, hess_calls;
  void value(int, double) {}
  void jacobian(int row, int var, double) { jac_calls.push_back({row, var}); }
  void hessian(int, int a, int b, double) {
    hess_calls.push_back(a < 0 || b < 0 ? SparsityEntry{0, -1} : SparsityEntry{std::max(a, b), std::min(a, b)});
  }
};

struct ValueSink {
  std::span<double> c;
  void value(int row, double v) { c[row] = v; }
  void jacobian(int, int, double) {}
  void hessian(int, int, int, double) {}
};

struct JacobianSink {
  std::span<double> values;
  const std::vector<int>& slots;
  size_t next = 0;
  void value(int, double) {}
  void jacobian(int, int, double v) {
    const int s = slots[next++];
    if (s >= 0) values[s] += v;
  }
  void hessian(int, int, int, double) {}
};

// Row -1 is the energy (weight obj_factor), rows >= 0 constraints (weight lambda[row]).
struct HessianSink {
  std::span<double> values;
  const std::vector<int>& slots;
  double obj_factor;
  std::span<const double> lambda;
  size_t next = 0;
  void value(int, double) {}
  void jacobian(int, int, double) {}
  void hessian(int row, int, int, double v) {
    const int s = slots[next++];
    if (s >= 0) values[s] += (row < 0 ? obj_factor : lambda[row]) * v;
  }
};

}  // namespace

EdgeStageProblem::EdgeStageProblem(const StageProblem& bishop) {
  const RodSystem& sys = bishop.system();
  const int N = sys.num_dofs;
  std::vector<double> x0(bishop.num_variables());
  bishop.start_point(x0);
  const std::vector<double> q_start = bishop.full_point(x0);  // fixed entries from the stage's clamps
  std::vector<bool> is_free(N, false);
  for (int d : bishop.free_dofs()) is_free[d] = true;

  SystemState st;
  evaluate_state(sys, q_start, st);
  for (size_t r = 0; r < sys.rods.size(); ++r) {
    const int off = sys.offset[r], n = sys.rods[r].edges();
    Strand s{.rod = ReferenceRod(sys.rods[r].parameters(), reference_frames_from_bishop(st.rods[r])),
             .bishop = sys.rods[r],
             .system_offset = off,
             .base = Vec3::Zero(),
             .edge_var = {},
             .theta_var = {},
             .fixed = {}};
    std::vector<bool> clamped(n + 1);
    for (int i = 0; i <= n; ++i) {
      const int d = off + BishopRod::vertex_dof(i);
      if (is_free[d] != is_free[d + 1] || is_free[d] != is_free[d + 2])
        throw std::invalid_argument("EdgeStageProblem: vertex " + std::to_string(i) + " of strand " +
                                    std::to_string(r) + " is clamped in some coordinates only");
      clamped[i] = !is_free[d];
    }
    if (!clamped[0])
      throw std::invalid_argument("EdgeStageProblem: vertex 0 of strand " + std::to_string(r) +
                                  " is not clamped, and edge-vector unknowns need it as the base point");
    const std::span<const double> qr(q_start.data() + off, static_cast<size_t>(sys.rods[r].num_dofs()));
    s.base = Vec3(qr[0], qr[1], qr[2]);
    s.fixed = edge_form(s.rod, qr);
    s.edge_var.assign(n, -1);
    s.theta_var.assign(n, -1);
    for (int j = 0; j < n; ++j)
      if (!(clamped[j] && clamped[j + 1])) s.edge_var[j] = num_vars_, num_vars_ += 3;
    for (int j = 0; j < n; ++j)
      if (is_free[off + sys.rods[r].theta_dof(j)]) s.theta_var[j] = num_vars_++;
    for (int a = 0, b = 1; b <= n; ++b) {
      if (!clamped[b]) continue;
      if (b > a + 1) {
        const Vec3 xa(qr[3 * a], qr[3 * a + 1], qr[3 * a + 2]), xb(qr[3 * b], qr[3 * b + 1], qr[3 * b + 2]);
        closures_.push_back({static_cast<int>(r), a, b, xb - xa});
      }
      a = b;
    }
    strands_.push_back(std::move(s));
  }
  x_start_.assign(num_vars_, 0.0);
  for (const auto& s : strands_) {
    const int n = s.rod.edges();
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) x_start_[s.edge_var[j] + c] = s.fixed[3 * j + c];
      if (s.theta_var[j] >= 0) x_start_[s.theta_var[j]] = s.fixed[3 * n + j];
    }
  }
  for (const auto& b : bishop.constraint_set().blocks()) desc_.push_back(b->describe());
  bishop_rows_ = bishop.num_constraints();
  rows_ = bishop_rows_ + 3 * static_cast<int>(closures_.size());

  std::vector<double> vs(bishop.num_variables()), cs(bishop_rows_);
  has_scales_ = bishop.scaling(objective_scale_, vs, cs);
  if (has_scales_) {
    // A position's scale: the Bishop stage scales every vertex coordinate alike.
    const auto& f = bishop.free_dofs();
    for (size_t i = 0; i < f.size(); ++i) {
      const int d = f[i];
      size_t r = 0;
      while (r + 1 < sys.rods.size() && d >= sys.offset[r + 1]) ++r;
      if (d - sys.offset[r] < 3 * sys.rods[r].num_vertices()) {
        position_scale_ = vs[i];
        break;
      }
    }
    bishop_row_scales_ = cs;
  }

  // Structures: the energy Hessian's entries first, then the constraints'.
  StructureSink sink;
  std::vector<std::vector<double>> qe;
  for (const auto& s : strands_) qe.push_back(s.fixed);
  energy_structure_pass(sink);
  int rows_seen = 0;
  struct RowCounter {
    StructureSink& inner;
    int& rows;
    void value(int row, double v) { rows = std::max(rows, row + 1), inner.value(row, v); }
    void jacobian(int row, int var, double v) { inner.jacobian(row, var, v); }
    void hessian(int row, int a, int b, double v) { inner.hessian(row, a, b, v); }
  } counter{sink, rows_seen};
  constraint_pass(qe, ConstraintOrder::Hessian, counter);
  if (rows_seen != rows_) throw std::logic_error("EdgeStageProblem: constraint rows differ from the Bishop stage");
  assign_first_call_slots(sink.jac_calls, rows_, num_vars_, jac_structure_, jac_call_slot_);
  assign_first_call_slots(sink.hess_calls, num_vars_, num_vars_, hess_structure_, hess_call_slot_);
}

const std::vector<std::vector<double>>& EdgeStageProblem::edge_forms(std::span<const double> x) const {
  thread_local std::vector<std::vector<double>> qe;
  qe.resize(strands_.size());
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    const int n = s.rod.edges();
    qe[r].assign(s.fixed.begin(), s.fixed.end());
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) qe[r][3 * j + c] = x[s.edge_var[j] + c];
      if (s.theta_var[j] >= 0) qe[r][3 * n + j] = x[s.theta_var[j]];
    }
  }
  return qe;
}

std::array<int, 8> EdgeStageProblem::stencil_variables(const Strand& s, int i) {
  const auto ev = [&](int j, int c) { return s.edge_var[j] < 0 ? -1 : s.edge_var[j] + c; };
  return {ev(i - 1, 0), ev(i - 1, 1), ev(i - 1, 2), ev(i, 0), ev(i, 1), ev(i, 2), s.theta_var[i - 1], s.theta_var[i]};
}

template <class Sink>
void EdgeStageProblem::energy_hessian_pass(const std::vector<std::vector<double>>& qe, Sink& sink) const {
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    for_each_edge_stencil(s.rod, qe[r], [&](int i, const EdgeStencil& st) {
      const std::array<int, 8> v = stencil_variables(s, i);
      for (int a = 0; a < 8; ++a)
        for (int b = 0; b <= a; ++b) sink.hessian(-1, v[a], v[b], st.hessian(a, b));
    });
  }
}

template <class Sink>
void EdgeStageProblem::energy_structure_pass(Sink& sink) const {
  for (const Strand& s : strands_)
    for_each_edge_stencil_vertex(s.rod, [&](int i) {
      const std::array<int, 8> v = stencil_variables(s, i);
      for (int a = 0; a < 8; ++a)
        for (int b = 0; b <= a; ++b) sink.hessian(-1, v[a], v[b], 0.0);
    });
}

template <class Sink>
void EdgeStageProblem::constraint_pass(const std::vector<std::vector<double>>& qe, ConstraintOrder order,
                                       Sink& sink) const {
  const bool first = order != ConstraintOrder::Value, second = order == ConstraintOrder::Hessian;
  const auto edge_var = [&](const Strand& s, int j, int c) { return s.edge_var[j] < 0 ? -1 : s.edge_var[j] + c; };
  // The four variables of edge j's local kernels: e^j (3), theta^j.
  const auto local_vars = [&](const Strand& s, int j) {
    return std::array<int, 4>{edge_var(s, j, 0), edge_var(s, j, 1), edge_var(s, j, 2), s.theta_var[j]};
  };
  // A row given by a LocalConstraint<R, 4> of edge j, scaled by w, plus a constant.
  const auto local_rows = [&](int row, const auto& lc, const std::array<int, 4>& v, double w, double constant) {
    for (int r = 0; r < lc.rows; ++r) {
      sink.value(row + r, w * lc.value[r] + constant);
      if (first)
        for (int k = 0; k < 4; ++k) sink.jacobian(row + r, v[k], w * lc.gradient(r, k));
      if (second)
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b <= a; ++b) sink.hessian(row + r, v[a], v[b], w * lc.hessian[r](a, b));
    }
  };
  int row = 0;
  for (const auto& d : desc_) {
    const Strand& s = strands_[d.rod];
    const auto& q = qe[d.rod];
    const int n = s.rod.edges();
    switch (d.kind) {
      case ConstraintKind::EdgeLength: {
        const Vec3 e = edge_of(q, d.index);
        const double len = e.norm();
        const Vec3 t = e / len;
        sink.value(row, len - d.value);
        if (first)
          for (int c = 0; c < 3; ++c) sink.jacobian(row, edge_var(s, d.index, c), t[c]);
        if (second)
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b <= a; ++b)
              sink.hessian(row, edge_var(s, d.index, a), edge_var(s, d.index, b), ((a == b) - t[a] * t[b]) / len);
        row += 1;
        break;
      }
      case ConstraintKind::Plane: {
        sink.value(row, d.vector.dot(edge_of(q, d.index)));
        if (first)
          for (int c = 0; c < 3; ++c) sink.jacobian(row, edge_var(s, d.index, c), d.vector[c]);
        row += 1;
        break;
      }
      case ConstraintKind::EndFrameAlignment: {
        const auto lc = end_frame_alignment_of_edge(s.rod, edge_of(q, d.index), q[3 * n + d.index], d.index, d.vector,
                                                    order);
        local_rows(row, lc, local_vars(s, d.index), 1.0, 0.0);
        row += 1;
        break;
      }
      case ConstraintKind::OverlapVector:
      case ConstraintKind::OverlapPaper:
      case ConstraintKind::InterpolatedOverlapVector:
      case ConstraintKind::InterpolatedOverlapPaper: {
        const Strand& bottom = strands_[d.bottom_rod];
        const auto& qb = qe[d.bottom_rod];
        const bool interpolated =
            d.kind == ConstraintKind::InterpolatedOverlapVector || d.kind == ConstraintKind::InterpolatedOverlapPaper;
        const bool vector_form = d.kind == ConstraintKind::OverlapVector || d.kind == ConstraintKind::InterpolatedOverlapVector;
        // D = x(top) - x(bottom), each point its base plus the edges before it (the last one weighted
        // by the point's fraction along it, for a material point).
        struct Term {
          int var;  // first of the edge's 3 variables
          double weight;
        };
        std::vector<Term> sum;
        Vec3 D = s.base - bottom.base;
        // The point sum_a w_a x_{v+a} = x_0 + sum_j c_j e^j, c_j = sum of the w_a with v + a > j (x_0
        // is in D already): every edge before v counts whole, edges v .. v+2 in part.
        const auto add_point = [&](const Strand& st, const std::vector<double>& qs, int v,
                                   const std::array<double, 4>& w, double sign) {
          for (int j = 0; j < v + 3; ++j) {
            double c = 0;
            for (int a = std::max(j + 1 - v, 0); a < 4; ++a) c += w[a];
            if (c == 0.0) continue;
            D += sign * c * edge_of(qs, j);
            if (st.edge_var[j] >= 0) sum.push_back({st.edge_var[j], sign * c});
          }
        };
        // The rows from D and the top's panel normal m2 (a LocalConstraint<3, W> on the variables lv).
        const auto emit = [&](const auto& m2, const auto& lv) {
          constexpr int W = std::decay_t<decltype(m2)>::size;
          const double off = d.offset;
          if (vector_form) {
            // D - d m2: D linear in the edges, m2 local.
            for (int r = 0; r < 3; ++r) {
              sink.value(row + r, D[r] - off * m2.value[r]);
              if (first) {
                for (const auto& t : sum) sink.jacobian(row + r, t.var + r, t.weight);
                for (int k = 0; k < W; ++k) sink.jacobian(row + r, lv[k], -off * m2.gradient(r, k));
              }
              if (second)
                for (int a = 0; a < W; ++a)
                  for (int b = 0; b <= a; ++b) sink.hessian(row + r, lv[a], lv[b], -off * m2.hessian[r](a, b));
            }
            row += 3;
            return;
          }
          // (D.D - d^2) / (2d): its Hessian (dD^T dD) / d couples every pair of summed edges.
          sink.value(row, (D.squaredNorm() - off * off) / (2.0 * off));
          if (first)
            for (const auto& t : sum)
              for (int c = 0; c < 3; ++c) sink.jacobian(row, t.var + c, t.weight * D[c] / off);
          if (second)
            for (size_t u = 0; u < sum.size(); ++u)
              for (size_t w = 0; w <= u; ++w)
                for (int c = 0; c < 3; ++c)
                  sink.hessian(row, sum[u].var + c, sum[w].var + c, sum[u].weight * sum[w].weight / off);
          // D . m2 - d.
          sink.value(row + 1, D.dot(Vec3(m2.value[0], m2.value[1], m2.value[2])) - off);
          if (first) {
            for (const auto& t : sum)
              for (int c = 0; c < 3; ++c) sink.jacobian(row + 1, t.var + c, t.weight * m2.value[c]);
            for (int k = 0; k < W; ++k)
              sink.jacobian(row + 1, lv[k], D[0] * m2.gradient(0, k) + D[1] * m2.gradient(1, k) + D[2] * m2.gradient(2, k));
          }
          if (second) {
            // d(D . m2) = dD . m2 + D . dm2: the cross terms dD_c dm2_c. A variable both D and m2 depend on
            // (a material point's own edge) meets itself twice on the diagonal.
            for (const auto& t : sum)
              for (int c = 0; c < 3; ++c)
                for (int k = 0; k < W; ++k)
                  sink.hessian(row + 1, t.var + c, lv[k], (t.var + c == lv[k] ? 2.0 : 1.0) * t.weight * m2.gradient(c, k));
            for (int a = 0; a < W; ++a)
              for (int b = 0; b <= a; ++b)
                sink.hessian(row + 1, lv[a], lv[b],
                             D[0] * m2.hessian[0](a, b) + D[1] * m2.hessian[1](a, b) + D[2] * m2.hessian[2](a, b));
          }
          row += 2;
        };
        if (interpolated) {
          const MaterialPoint pt = material_point(d.top_sigma, n), pb = material_point(d.bottom_sigma, bottom.rod.edges());
          add_point(s, q, pt.first_vertex, pt.vertex_weights, 1.0);
          add_point(bottom, qb, pb.first_vertex, pb.vertex_weights, -1.0);
          const int k = pt.first_director;
          std::array<Vec3, 4> edges;
          std::array<double, 4> thetas;
          std::array<int, 16> vars;
          for (int a = 0; a < 4; ++a) {
            edges[a] = edge_of(q, k + a), thetas[a] = q[3 * n + k + a];
            const auto v = local_vars(s, k + a);
            std::copy(v.begin(), v.end(), vars.begin() + 4 * a);
          }
          emit(interpolated_panel_normal_of_edges(s.rod, edges, thetas, k, pt.director_weights, order), vars);
        } else {
          const int p = d.top_vertex, l = d.bottom_vertex, e = std::min(p, n - 1);
          if (p >= n)
            throw std::invalid_argument("EdgeStageProblem: an overlap at the last vertex of a strand is not supported");
          add_point(s, q, p, {1.0, 0.0, 0.0, 0.0}, 1.0);
          add_point(bottom, qb, l, {1.0, 0.0, 0.0, 0.0}, -1.0);
          emit(panel_normal_of_edge(s.rod, edge_of(q, e), q[3 * n + e], e, order), local_vars(s, e));
        }
        break;
      }
      case ConstraintKind::FixedVertex:
        throw std::logic_error("EdgeStageProblem: fixed vertices are eliminated, not constrained");
    }
  }
  for (const auto& cl : closures_) {
    const Strand& s = strands_[cl.strand];
    Vec3 sum = -cl.target;
    for (int j = cl.first_edge; j < cl.end_edge; ++j) sum += edge_of(qe[cl.strand], j);
    for (int r = 0; r < 3; ++r) {
      sink.value(row + r, sum[r]);
      if (first)
        for (int j = cl.first_edge; j < cl.end_edge; ++j) sink.jacobian(row + r, edge_var(s, j, r), 1.0);
    }
    row += 3;
  }
}

void EdgeStageProblem::start_point(std::span<double> x) const { std::copy(x_start_.begin(), x_start_.end(), x.begin()); }

double EdgeStageProblem::energy(std::span<const double> x) {
  const auto& qe = edge_forms(x);
  double E = 0;
  for (size_t r = 0; r < strands_.size(); ++r) E += energy_in_edges(strands_[r].rod, qe[r]).total();
  return E;
}

void EdgeStageProblem::gradient(std::span<const double> x, std::span<double> g) {
  const auto& qe = edge_forms(x);
  thread_local std::vector<double> gr;
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    const int n = s.rod.edges();
    gr.resize(qe[r].size());
    energy_gradient_in_edges(s.rod, qe[r], gr);
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) g[s.edge_var[j] + c] = gr[3 * j + c];
      if (s.theta_var[j] >= 0) g[s.theta_var[j]] = gr[3 * n + j];
    }
  }
}

bool EdgeStageProblem::gradient_term_magnitudes(std::span<const double> x, std::span<double> magnitudes) {
  const auto& qe = edge_forms(x);
  thread_local std::vector<double> gr, tr;
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    const int n = s.rod.edges();
    gr.resize(qe[r].size());
    tr.resize(qe[r].size());
    energy_gradient_in_edges(s.rod, qe[r], gr, tr);
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) magnitudes[s.edge_var[j] + c] = tr[3 * j + c];
      if (s.theta_var[j] >= 0) magnitudes[s.theta_var[j]] = tr[3 * n + j];
    }
  }
  return true;
}

bool EdgeStageProblem::representation_rounding(std::span<const double> x, std::span<double> rounding) {
  // An edge is stored as the difference of two vertices, each rounded to eps |x|; an angle through a
  // unit director, rounded to about eps.
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const auto& qe = edge_forms(x);
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    const int n = s.rod.edges();
    Vec3 xj = s.base;
    for (int j = 0; j < n; ++j) {
      const Vec3 xk = xj + edge_of(qe[r], j);
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) rounding[s.edge_var[j] + c] = eps * std::hypot(xj[c], xk[c]);
      if (s.theta_var[j] >= 0) rounding[s.theta_var[j]] = eps * std::max(1.0, std::abs(qe[r][3 * n + j]));
      xj = xk;
    }
  }
  return true;
}

void EdgeStageProblem::constraints(std::span<const double> x, std::span<double> c) {
  ValueSink sink{c};
  constraint_pass(edge_forms(x), ConstraintOrder::Value, sink);
}

void EdgeStageProblem::jacobian_values(std::span<const double> x, std::span<double> values) {
  std::fill(values.begin(), values.end(), 0.0);
  JacobianSink sink{values, jac_call_slot_};
  constraint_pass(edge_forms(x), ConstraintOrder::Gradient, sink);
}

void EdgeStageProblem::hessian_values(std::span<const double> x, double obj_factor, std::span<const double> lambda,
                                      std::span<double> values) {
  std::fill(values.begin(), values.end(), 0.0);
  const auto& qe = edge_forms(x);
  HessianSink sink{values, hess_call_slot_, obj_factor, lambda};
  energy_hessian_pass(qe, sink);
  constraint_pass(qe, ConstraintOrder::Hessian, sink);
}

bool EdgeStageProblem::scaling(double& objective, std::span<double> variables, std::span<double> constraints) const {
  if (!has_scales_) return false;
  objective = objective_scale_;
  for (const auto& s : strands_) {
    const int n = s.rod.edges();
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) variables[s.edge_var[j] + c] = position_scale_;
      if (s.theta_var[j] >= 0) variables[s.theta_var[j]] = 1.0;
    }
  }
  for (int k = 0; k < bishop_rows_; ++k) constraints[k] = bishop_row_scales_[k];
  for (int k = bishop_rows_; k < rows_; ++k) constraints[k] = position_scale_;
  return true;
}

std::vector<double> EdgeStageProblem::bishop_full_point(std::span<const double> x) const {
  const auto& qe = edge_forms(x);
  std::vector<double> out;
  for (size_t r = 0; r < strands_.size(); ++r) {
    const Strand& s = strands_[r];
    const auto q = vertex_form(s.rod, qe[r], s.base);
    const auto g = strand_geometry(s.rod, q);
    const auto qb = bishop_dofs_from_geometry(s.bishop, g.vertices, g.directors);
    out.insert(out.end(), qb.begin(), qb.end());
  }
  return out;
}

std::vector<double> EdgeStageProblem::point_from_bishop(std::span<const double> q_bishop) const {
  std::vector<double> x(num_vars_, 0.0);
  for (const auto& s : strands_) {
    const int n = s.rod.edges();
    const std::span<const double> qb(q_bishop.data() + s.system_offset, static_cast<size_t>(s.bishop.num_dofs()));
    RodState st;
    evaluate_state(s.bishop, qb, st);
    const StrandGeometry g = strand_geometry(s.bishop, st);
    const auto q = dofs_from_geometry(s.rod, g.vertices, g.directors, s.fixed[3 * n]);
    const auto qe = edge_form(s.rod, q);
    for (int j = 0; j < n; ++j) {
      if (s.edge_var[j] >= 0)
        for (int c = 0; c < 3; ++c) x[s.edge_var[j] + c] = qe[3 * j + c];
      if (s.theta_var[j] >= 0) x[s.theta_var[j]] = qe[3 * n + j];
    }
  }
  return x;
}

}  // namespace iss
