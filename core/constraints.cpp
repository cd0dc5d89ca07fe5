#include "iss/constraints.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "iss/alignment_kernel.hpp"
#include "iss/jets.hpp"
#include "iss/overlap_kernels.hpp"

namespace iss {

void evaluate_state(const RodSystem& sys, std::span<const double> q, SystemState& s) {
  s.rods.resize(sys.rods.size());
  for (size_t r = 0; r < sys.rods.size(); ++r)
    evaluate_state(sys.rods[r], q.subspan(sys.offset[r], sys.rods[r].num_dofs()), s.rods[r]);
}

namespace {

int xdof(const RodSystem& sys, int rod, int vertex, int coord) { return sys.offset[rod] + 3 * vertex + coord; }

// A scalar of edge j's vector e^j = x_{j+1} - x_j: structure x_j, x_{j+1}, Jacobian (-w, w) with w
// its gradient in e^j.
class EdgeVectorConstraint : public ConstraintBlock {
 public:
  EdgeVectorConstraint(int rod, int edge) : rod_(rod), j_(edge) {}
  int rows() const override { return 1; }
  std::vector<SparsityEntry> structure(const RodSystem& sys) const override {
    std::vector<SparsityEntry> s;
    for (int v : {j_, j_ + 1})
      for (int r = 0; r < 3; ++r) s.push_back({0, xdof(sys, rod_, v, r)});
    return s;
  }
  void jacobian(const RodSystem&, const SystemState& st, std::span<double> v) const override {
    const Vec3 w = gradient(st.rods[rod_]);
    for (int r = 0; r < 3; ++r) v[r] = -w[r], v[3 + r] = w[r];
  }

 protected:
  virtual Vec3 gradient(const RodState& s) const = 0;
  int rod_, j_;
};

class EdgeLength final : public EdgeVectorConstraint {
 public:
  EdgeLength(int rod, int edge, double len) : EdgeVectorConstraint(rod, edge), len_(len) {}
  std::string kind() const override { return "edge_length"; }
  ConstraintDescriptor describe() const override { return {ConstraintKind::EdgeLength, rod_, j_, len_}; }
  void evaluate(const RodSystem&, const SystemState& st, std::span<double> c) const override {
    c[0] = st.rods[rod_].length[j_] - len_;
  }

 private:
  Vec3 gradient(const RodState& s) const override { return s.t[j_]; }
  double len_;
};

class FixedVertex final : public ConstraintBlock {
 public:
  FixedVertex(int rod, int vertex, const Vec3& target) : rod_(rod), i_(vertex), target_(target) {}
  int rows() const override { return 3; }
  std::string kind() const override { return "fixed_vertex"; }
  ConstraintDescriptor describe() const override { return {ConstraintKind::FixedVertex, rod_, i_, 0.0, target_}; }
  std::vector<SparsityEntry> structure(const RodSystem& sys) const override {
    return {{0, xdof(sys, rod_, i_, 0)}, {1, xdof(sys, rod_, i_, 1)}, {2, xdof(sys, rod_, i_, 2)}};
  }
  void evaluate(const RodSystem&, const SystemState& st, std::span<double> c) const override {
    for (int r = 0; r < 3; ++r) c[r] = st.rods[rod_].x[i_][r] - target_[r];
  }
  void jacobian(const RodSystem&, const SystemState&, std::span<double> v) const override {
    v[0] = v[1] = v[2] = 1.0;
  }

 private:
  int rod_, i_;
  Vec3 target_;
};

class Plane final : public EdgeVectorConstraint {
 public:
  Plane(int rod, int edge, const Vec3& n) : EdgeVectorConstraint(rod, edge), n_(n) {}
  std::string kind() const override { return "plane"; }
  ConstraintDescriptor describe() const override { return {ConstraintKind::Plane, rod_, j_, 0.0, n_}; }
  void evaluate(const RodSystem&, const SystemState& st, std::span<double> c) const override {
    c[0] = n_.dot(st.rods[rod_].e[j_]);
  }

 private:
  Vec3 gradient(const RodState&) const override { return n_; }
  Vec3 n_;
};

// Helper for constraints that read edge j's frame: structure x_0 .. x_{j+1} and theta^j of a rod.
std::vector<int> frame_columns(const RodSystem& sys, int rod, int j) {
  std::vector<int> cols;
  for (int i = 0; i <= j + 1; ++i)
    for (int r = 0; r < 3; ++r) cols.push_back(xdof(sys, rod, i, r));
  cols.push_back(sys.offset[rod] + sys.rods[rod].theta_dof(j));
  return cols;
}

// Edge j's alignment, its value the shared kernel of alignment_kernel.hpp on t^j and m1^j; the
// Jacobian differentiates that kernel with first-order jets and chains it through the Bishop frame.
class EndFrameAlignment final : public ConstraintBlock {
 public:
  EndFrameAlignment(int rod, int edge, const Vec3& d) : rod_(rod), j_(edge), d_(d.normalized()) {}
  int rows() const override { return 1; }
  std::string kind() const override { return "end_frame_alignment"; }
  ConstraintDescriptor describe() const override { return {ConstraintKind::EndFrameAlignment, rod_, j_, 0.0, d_}; }
  ConstraintUnit unit() const override { return ConstraintUnit::Radian; }
  std::vector<SparsityEntry> structure(const RodSystem& sys) const override {
    std::vector<SparsityEntry> s;
    for (int c : frame_columns(sys, rod_, j_)) s.push_back({0, c});
    return s;
  }
  void evaluate(const RodSystem&, const SystemState& st, std::span<double> c) const override {
    const auto& s = st.rods[rod_];
    c[0] = alignment_kernel::end_frame_alignment(refrod::v3(s.t[j_]), refrod::v3(s.m1[j_]), d_);
  }
  void jacobian(const RodSystem& sys, const SystemState& st, std::span<double> v) const override {
    using J = refrod::ad::Jet1<6>;
    const auto& rod = sys.rods[rod_];
    const auto& s = st.rods[rod_];
    refrod::V3<J> t, m1;  // local numbers: t^j (0 .. 2), m1^j (3 .. 5)
    for (int c = 0; c < 3; ++c) {
      t[c] = refrod::ad::seed<refrod::ad::Jet1, 6>(s.t[j_][c], c);
      m1[c] = refrod::ad::seed<refrod::ad::Jet1, 6>(s.m1[j_][c], 3 + c);
    }
    const auto d = alignment_kernel::end_frame_alignment(t, m1, d_).g;
    std::vector<double> g(rod.num_dofs(), 0.0);
    add_frame_functional_gradient(rod, s, j_, Vec3(d[3], d[4], d[5]), Vec3::Zero(), Vec3(d[0], d[1], d[2]), 1.0, g);
    int k = 0;
    for (int c : frame_columns(sys, rod_, j_)) v[k++] = g[c - sys.offset[rod_]];
  }

 private:
  int rod_, j_;
  Vec3 d_;
};

// An overlap block of R rows: a kernel of overlap_kernels.hpp on K local numbers of the two strands
// (Derived::local_values, and Derived::rows_of templated on the scalar) over Derived::columns. The
// Jacobian differentiates the kernel with first-order jets; Derived::chain maps a row's local gradient
// d onto the columns, the top's normals through the Bishop frames (add_frame_functional_gradient),
// which move with every vertex before them. g: a zeroed work vector of the top strand's DOFs.
template <class Derived, int R, int K>
class LocalOverlap : public ConstraintBlock {
 public:
  LocalOverlap(int top_rod, int bottom_rod) {
    if (top_rod == bottom_rod) throw std::invalid_argument("overlap: a strand cannot overlap itself");
  }
  int rows() const override { return R; }
  std::vector<SparsityEntry> structure(const RodSystem& sys) const override {
    std::vector<SparsityEntry> s;
    const auto cols = self().columns(sys);
    for (int r = 0; r < R; ++r)
      for (int c : cols) s.push_back({r, c});
    return s;
  }
  void evaluate(const RodSystem& sys, const SystemState& st, std::span<double> c) const override {
    const auto rows = self().rows_of(sys, self().local_values(sys, st));
    for (int r = 0; r < R; ++r) c[r] = rows[r];
  }
  void jacobian(const RodSystem& sys, const SystemState& st, std::span<double> values) const override {
    using J = refrod::ad::Jet1<K>;
    const auto v = self().local_values(sys, st);
    std::array<J, K> jv;
    for (int k = 0; k < K; ++k) jv[k] = refrod::ad::seed<refrod::ad::Jet1, K>(v[k], k);
    const auto rows = self().rows_of(sys, jv);
    const auto cols = self().columns(sys);
    std::vector<double> g(sys.rods[self().top_rod()].num_dofs());
    for (int r = 0; r < R; ++r) {
      std::fill(g.begin(), g.end(), 0.0);
      self().chain(sys, st, rows[r].g, g, cols, values.subspan(static_cast<size_t>(r) * cols.size(), cols.size()));
    }
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

// The overlap at the nearest vertices, on 9 local numbers: the top's vertex, the top's panel normal
// m2 on the edge there, the bottom's vertex.
template <int R>
class NearestVertexOverlap final : public LocalOverlap<NearestVertexOverlap<R>, R, 9> {
 public:
  static constexpr int kLocal = 9;
  explicit NearestVertexOverlap(const OverlapSpec& o)
      : LocalOverlap<NearestVertexOverlap<R>, R, kLocal>(o.top_rod, o.bottom_rod), o_(o) {}
  std::string kind() const override { return R == 3 ? "overlap_vector" : "overlap_paper"; }
  ConstraintDescriptor describe() const override {
    return {R == 3 ? ConstraintKind::OverlapVector : ConstraintKind::OverlapPaper,
            o_.top_rod, 0, 0.0, Vec3::Zero(), o_.bottom_rod, o_.top_vertex, o_.bottom_vertex, o_.offset};
  }

  // What LocalOverlap asks of it.
  int top_rod() const { return o_.top_rod; }
  // Top: x_0 .. x_{j+1} and theta^j (edge j's frame, which holds the vertex); bottom: its vertex.
  std::vector<int> columns(const RodSystem& sys) const {
    auto cols = frame_columns(sys, o_.top_rod, edge(sys));
    for (int r = 0; r < 3; ++r) cols.push_back(xdof(sys, o_.bottom_rod, o_.bottom_vertex, r));
    return cols;
  }
  std::array<double, kLocal> local_values(const RodSystem& sys, const SystemState& st) const {
    const auto& a = st.rods[o_.top_rod];
    const auto& b = st.rods[o_.bottom_rod];
    std::array<double, kLocal> v{};
    for (int c = 0; c < 3; ++c) {
      v[c] = a.x[o_.top_vertex][c];
      v[3 + c] = a.m2[edge(sys)][c];
      v[6 + c] = b.x[o_.bottom_vertex][c];
    }
    return v;
  }
  template <class T>
  std::array<T, R> rows_of(const RodSystem&, const std::array<T, kLocal>& v) const {
    const refrod::V3<T> top{{v[0], v[1], v[2]}}, m2{{v[3], v[4], v[5]}}, bottom{{v[6], v[7], v[8]}};
    const auto D = top - bottom;
    return overlap_kernel::rows<R>(D, m2, o_.offset);
  }
  template <class Gradient>
  void chain(const RodSystem& sys, const SystemState& st, const Gradient& d, std::vector<double>& g,
             const std::vector<int>& cols, std::span<double> row) const {
    add_frame_functional_gradient(sys.rods[o_.top_rod], st.rods[o_.top_rod], edge(sys), Vec3::Zero(),
                                  Vec3(d[3], d[4], d[5]), Vec3::Zero(), 1.0, g);
    for (int c = 0; c < 3; ++c) g[3 * o_.top_vertex + c] += d[c];
    const size_t top_cols = cols.size() - 3;
    for (size_t k = 0; k < top_cols; ++k) row[k] = g[cols[k] - sys.offset[o_.top_rod]];
    for (int c = 0; c < 3; ++c) row[top_cols + c] = d[6 + c];
  }

 private:
  // The top's edge whose normal the overlap reads: the one starting at the vertex (the last at the end).
  int edge(const RodSystem& sys) const { return std::min(o_.top_vertex, sys.rods[o_.top_rod].edges() - 1); }

  OverlapSpec o_;
};

// The overlap at material points, on 36 local numbers: the top's four interpolation vertices and
// four edge normals m2, the bottom's four vertices.
template <int R>
class InterpolatedOverlap final : public LocalOverlap<InterpolatedOverlap<R>, R, 36> {
 public:
  static constexpr int kLocal = 36;
  InterpolatedOverlap(const InterpolatedOverlapSpec& o, ConstraintKind kind)
      : LocalOverlap<InterpolatedOverlap<R>, R, kLocal>(o.top_rod, o.bottom_rod), o_(o), kind_(kind) {}
  std::string kind() const override { return R == 3 ? "interpolated_overlap_vector" : "interpolated_overlap_paper"; }
  ConstraintDescriptor describe() const override {
    ConstraintDescriptor d{kind_, o_.top_rod};
    d.bottom_rod = o_.bottom_rod;
    d.offset = o_.offset;
    d.top_sigma = o_.top_sigma, d.bottom_sigma = o_.bottom_sigma;
    return d;
  }

  // What LocalOverlap asks of it.
  int top_rod() const { return o_.top_rod; }
  // Top: x_0 .. x_{k+4} and theta^k .. theta^{k+3} (the frames of edges k .. k+3, k the first
  // director; they contain the interpolation vertices); bottom: its four interpolation vertices.
  std::vector<int> columns(const RodSystem& sys) const {
    const MaterialPoint pt = top_point(sys), pb = bottom_point(sys);
    auto cols = frame_columns(sys, o_.top_rod, pt.first_director + 3);
    for (int a = 0; a < 3; ++a)
      cols.insert(cols.end() - 1, sys.offset[o_.top_rod] + sys.rods[o_.top_rod].theta_dof(pt.first_director + a));
    for (int a = 0; a < 4; ++a)
      for (int r = 0; r < 3; ++r) cols.push_back(xdof(sys, o_.bottom_rod, pb.first_vertex + a, r));
    return cols;
  }
  std::array<double, kLocal> local_values(const RodSystem& sys, const SystemState& st) const {
    const MaterialPoint pt = top_point(sys), pb = bottom_point(sys);
    const auto& a = st.rods[o_.top_rod];
    const auto& b = st.rods[o_.bottom_rod];
    std::array<double, kLocal> v{};
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) {
        v[3 * i + c] = a.x[pt.first_vertex + i][c];
        v[12 + 3 * i + c] = a.m2[pt.first_director + i][c];
        v[24 + 3 * i + c] = b.x[pb.first_vertex + i][c];
      }
    return v;
  }
  template <class T>
  std::array<T, R> rows_of(const RodSystem& sys, const std::array<T, kLocal>& v) const {
    const MaterialPoint pt = top_point(sys), pb = bottom_point(sys);
    auto four = [&](int first) {
      std::array<refrod::V3<T>, 4> p;
      for (int i = 0; i < 4; ++i) p[i] = refrod::V3<T>{{v[first + 3 * i], v[first + 3 * i + 1], v[first + 3 * i + 2]}};
      return p;
    };
    const auto D = overlap_kernel::combine(four(0), pt.vertex_weights) - overlap_kernel::combine(four(24), pb.vertex_weights);
    const auto m2 = overlap_kernel::interpolated_normal(four(12), pt.director_weights);
    return overlap_kernel::rows<R>(D, m2, o_.offset);
  }
  template <class Gradient>
  void chain(const RodSystem& sys, const SystemState& st, const Gradient& d, std::vector<double>& g,
             const std::vector<int>& cols, std::span<double> row) const {
    const MaterialPoint pt = top_point(sys);
    for (int a = 0; a < 4; ++a) {
      for (int c = 0; c < 3; ++c) g[3 * (pt.first_vertex + a) + c] += d[3 * a + c];
      add_frame_functional_gradient(sys.rods[o_.top_rod], st.rods[o_.top_rod], pt.first_director + a, Vec3::Zero(),
                                    Vec3(d[12 + 3 * a], d[13 + 3 * a], d[14 + 3 * a]), Vec3::Zero(), 1.0, g);
    }
    const int top_cols = static_cast<int>(cols.size()) - 12;
    for (int k = 0; k < top_cols; ++k) row[k] = g[cols[k] - sys.offset[o_.top_rod]];
    for (int k = 0; k < 12; ++k) row[top_cols + k] = d[24 + k];
  }

 private:
  MaterialPoint top_point(const RodSystem& sys) const { return material_point(o_.top_sigma, sys.rods[o_.top_rod].edges()); }
  MaterialPoint bottom_point(const RodSystem& sys) const {
    return material_point(o_.bottom_sigma, sys.rods[o_.bottom_rod].edges());
  }

  InterpolatedOverlapSpec o_;
  ConstraintKind kind_;
};

}  // namespace

namespace {
// Cubic Lagrange weights of the nodes 0, 1, 2, 3 at t.
std::array<double, 4> cubic_weights(double t) {
  std::array<double, 4> w{};
  for (int a = 0; a < 4; ++a) {
    double num = 1, den = 1;
    for (int b = 0; b < 4; ++b)
      if (b != a) num *= t - b, den *= a - b;
    w[a] = num / den;
  }
  return w;
}
}  // namespace

MaterialPoint material_point(double sigma, int edges) {
  if (edges < 4)
    throw std::invalid_argument("material_point: a strand of " + std::to_string(edges) +
                                " edges is too short for an interpolated crossing (at least 4)");
  if (!(sigma >= 0.5 && sigma <= edges - 0.5))
    throw std::invalid_argument("material_point: coordinate " + std::to_string(sigma) + " is outside [1/2, " +
                                std::to_string(edges) + " - 1/2], beyond the first or last edge midpoint");
  MaterialPoint p;
  p.sigma = sigma;
  p.edge = std::min(static_cast<int>(std::floor(sigma)), edges - 1);
  // Vertices v .. v+3 around sigma (vertex i at sigma = i), edge midpoints k .. k+3 (at k + a + 1/2).
  p.first_vertex = std::clamp(p.edge - 1, 0, edges - 3);
  p.vertex_weights = cubic_weights(sigma - p.first_vertex);
  p.first_director = std::clamp(static_cast<int>(std::floor(sigma - 0.5)) - 1, 0, edges - 4);
  p.director_weights = cubic_weights(sigma - 0.5 - p.first_director);
  return p;
}

std::unique_ptr<ConstraintBlock> interpolated_overlap_vector_constraint(const InterpolatedOverlapSpec& o) {
  return std::make_unique<InterpolatedOverlap<3>>(o, ConstraintKind::InterpolatedOverlapVector);
}
std::unique_ptr<ConstraintBlock> interpolated_overlap_paper_constraint(const InterpolatedOverlapSpec& o) {
  return std::make_unique<InterpolatedOverlap<2>>(o, ConstraintKind::InterpolatedOverlapPaper);
}

std::unique_ptr<ConstraintBlock> edge_length_constraint(int rod, int edge, double len) {
  return std::make_unique<EdgeLength>(rod, edge, len);
}
std::unique_ptr<ConstraintBlock> fixed_vertex_constraint(int rod, int vertex, const Vec3& target) {
  return std::make_unique<FixedVertex>(rod, vertex, target);
}
std::unique_ptr<ConstraintBlock> plane_constraint(int rod, int edge, const Vec3& normal) {
  return std::make_unique<Plane>(rod, edge, normal);
}
std::unique_ptr<ConstraintBlock> end_frame_alignment_constraint(int rod, int edge, const Vec3& target) {
  return std::make_unique<EndFrameAlignment>(rod, edge, target);
}
std::unique_ptr<ConstraintBlock> overlap_paper_constraint(const OverlapSpec& o) {
  return std::make_unique<NearestVertexOverlap<2>>(o);
}
std::unique_ptr<ConstraintBlock> overlap_vector_constraint(const OverlapSpec& o) {
  return std::make_unique<NearestVertexOverlap<3>>(o);
}

void ConstraintSet::add(std::unique_ptr<ConstraintBlock> b) { blocks_.push_back(std::move(b)); }

void ConstraintSet::finalize(const RodSystem& sys) {
  rows_ = 0;
  structure_.clear();
  row_offset_.clear(), nnz_offset_.clear(), row_block_.clear();
  for (size_t b = 0; b < blocks_.size(); ++b) {
    row_offset_.push_back(rows_);
    nnz_offset_.push_back(static_cast<int>(structure_.size()));
    for (const auto& e : blocks_[b]->structure(sys)) structure_.push_back({rows_ + e.row, e.col});
    for (int r = 0; r < blocks_[b]->rows(); ++r) row_block_.push_back(static_cast<int>(b));
    rows_ += blocks_[b]->rows();
  }
  nnz_offset_.push_back(static_cast<int>(structure_.size()));
}

void ConstraintSet::evaluate(const RodSystem& sys, const SystemState& s, std::span<double> c) const {
  for (size_t b = 0; b < blocks_.size(); ++b)
    blocks_[b]->evaluate(sys, s, c.subspan(row_offset_[b], blocks_[b]->rows()));
}

void ConstraintSet::jacobian(const RodSystem& sys, const SystemState& s, std::span<double> values) const {
  for (size_t b = 0; b < blocks_.size(); ++b)
    blocks_[b]->jacobian(sys, s, values.subspan(nnz_offset_[b], nnz_offset_[b + 1] - nnz_offset_[b]));
}

}  // namespace iss
