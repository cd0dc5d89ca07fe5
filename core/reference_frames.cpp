// The reference-frame strand itself: its frames (made, checked, re-based), its Hessian structure,
// the conversions between vertex and edge-vector unknowns, the reference twist and the strand's
// geometry (reference_rod.hpp).
#include "iss/reference_rod.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "reference_rod_internal.hpp"

namespace iss {

using refrod::V3;
using reference_rod_internal::check_edge_form;
using reference_rod_internal::edge_of;
using reference_rod_internal::vertex;

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

void check_frames(const RodParameters& p, const ReferenceFrames& f) {
  const size_t n = static_cast<size_t>(p.edges);
  if (f.tangent.size() != n || f.director.size() != n || f.twist.size() != n + 1)
    throw std::invalid_argument("ReferenceRod: frames need one tangent and director per edge, n + 1 twists");
  // The derivative layers use identities of orthonormal frames (reference_rod.hpp); frames made by
  // make_reference_frames or reference_frames_at satisfy them to rounding.
  for (size_t j = 0; j < n; ++j) {
    const Vec3 &t = f.tangent[j], &a = f.director[j];
    if (std::abs(t.norm() - 1.0) > 1e-12 || std::abs(a.norm() - 1.0) > 1e-12 || std::abs(t.dot(a)) > 1e-12)
      throw std::invalid_argument("ReferenceRod: reference frames must be orthonormal (use make_reference_frames)");
  }
}

// Wraps v onto the branch within pi of `near`.
double unwrap(double v, double near) { return near + std::remainder(v - near, kTwoPi); }

Vec3 to_vec(const V3<double>& v) { return Vec3(v[0], v[1], v[2]); }

refrod::EdgeFrame<double> frame_at(const ReferenceRod& rod, std::span<const double> q, int j) {
  const Vec3 e = vertex(q, j + 1) - vertex(q, j);
  return refrod::edge_frame(refrod::v3(e), q[rod.theta_dof(j)], rod.frames().tangent[j], rod.frames().director[j]);
}
}  // namespace

// ---------------------------------------------------------------------------------------------
ReferenceFrames make_reference_frames(const std::vector<Vec3>& tangents, const std::vector<Vec3>& directors) {
  if (tangents.size() != directors.size() || tangents.size() < 2)
    throw std::invalid_argument("make_reference_frames: need as many directors as tangents, at least 2");
  const int n = static_cast<int>(tangents.size());
  ReferenceFrames f;
  f.tangent.resize(n), f.director.resize(n);
  f.twist.assign(n + 1, 0.0);
  for (int j = 0; j < n; ++j) {
    f.tangent[j] = tangents[j].normalized();
    f.director[j] = (directors[j] - directors[j].dot(f.tangent[j]) * f.tangent[j]).normalized();
  }
  for (int i = 1; i < n; ++i) {
    const Vec3 p = parallel_transport(f.director[i - 1], f.tangent[i - 1], f.tangent[i]);
    f.twist[i] = signed_angle(p, f.director[i], f.tangent[i]);
  }
  return f;
}

ReferenceFrames reference_frames_from_bishop(const RodState& s) { return make_reference_frames(s.t, s.u); }

ReferenceRod::ReferenceRod(const RodParameters& p, ReferenceFrames frames)
    : StrandLayout(p.edges), p_(p), f_(std::move(frames)) {
  if (p.edges < 2) throw std::invalid_argument("ReferenceRod: a strand needs at least 2 edges");
  if (!(p.rest_edge_length > 0)) throw std::invalid_argument("ReferenceRod: rest edge length must be positive");
  check_frames(p_, f_);
  const int n = p.edges;
  // Union of the stencils' lower triangles, sorted by (row, col), written down row by row instead
  // of sorting the stencils' 66 (n - 1) entries (a stage builds one rod per strand per subproblem).
  // A stencil i holds x_{i-1}, x_i, x_{i+1}, theta^{i-1}, theta^i (1 <= i <= n - 1), so the columns
  // c <= r of row r are:
  //  * vertex v's rows: the vertex columns from x_{max(v-2, 0)} on, contiguous up to r;
  //  * theta^j's rows (stencils max(j, 1) .. min(j + 1, n - 1)): the contiguous vertex columns of
  //    those stencils, then theta^{j-1} (if j >= 1) and theta^j.
  // The tests compare this with the sorted union.
  const int nd = num_dofs(), nvd = 3 * (n + 1);
  std::vector<int> row_start(nd + 1), first_col(nd), vertex_cols(nd), first_theta(nd);
  for (int r = 0; r < nd; ++r) {
    if (r < nvd) {
      first_col[r] = 3 * std::max(r / 3 - 2, 0);
      vertex_cols[r] = r - first_col[r] + 1;
      first_theta[r] = nd;
      row_start[r + 1] = row_start[r] + vertex_cols[r];
    } else {
      const int j = r - nvd, lo = std::max(j, 1), hi = std::min(j + 1, n - 1);
      first_col[r] = 3 * (lo - 1);
      vertex_cols[r] = 3 * (hi + 2) - first_col[r];
      first_theta[r] = theta_dof(std::max(j - 1, 0));
      row_start[r + 1] = row_start[r] + vertex_cols[r] + (r - first_theta[r] + 1);
    }
  }
  structure_.resize(row_start[nd]);
  for (int r = 0; r < nd; ++r) {
    int k = row_start[r];
    for (int c = first_col[r]; c < first_col[r] + vertex_cols[r]; ++c) structure_[k++] = {r, c};
    for (int c = first_theta[r]; c <= r; ++c) structure_[k++] = {r, c};
  }
  auto position = [&](int r, int c) {
    return c < nvd ? row_start[r] + (c - first_col[r]) : row_start[r] + vertex_cols[r] + (c - first_theta[r]);
  };
  stencil_index_.assign(n, {});
  for (int i = 1; i < n; ++i) {
    const auto d = stencil_dofs(i);
    for (int a = 0; a < 11; ++a)
      for (int b = 0; b <= a; ++b) stencil_index_[i][a * (a + 1) / 2 + b] = position(d[a], d[b]);
  }
}

void ReferenceRod::set_frames(ReferenceFrames f) {
  check_frames(p_, f);
  f_ = std::move(f);
}

std::vector<double> edge_form(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  std::vector<double> qe(static_cast<size_t>(edge_form_size(rod)));
  for (int j = 0; j < n; ++j) {
    const Vec3 e = vertex(q, j + 1) - vertex(q, j);
    for (int r = 0; r < 3; ++r) qe[3 * j + r] = e[r];
    qe[3 * n + j] = q[rod.theta_dof(j)];
  }
  return qe;
}

std::vector<double> vertex_form(const ReferenceRod& rod, std::span<const double> qe, const Vec3& base) {
  check_edge_form(rod, qe, "vertex_form");
  const int n = rod.edges();
  std::vector<double> q(static_cast<size_t>(rod.num_dofs()));
  Vec3 x = base;
  for (int i = 0; i <= n; ++i) {
    for (int r = 0; r < 3; ++r) q[3 * i + r] = x[r];
    if (i < n) x += edge_of(qe, i);
  }
  for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = qe[3 * n + j];
  return q;
}

double reference_twist(const ReferenceRod& rod, std::span<const double> q, int i) {
  if (i < 1 || i >= rod.edges()) throw std::out_of_range("reference_twist: interior vertices only");
  const auto r = rod.vertex_reference(i);
  const Vec3 e0 = vertex(q, i) - vertex(q, i - 1), e1 = vertex(q, i + 1) - vertex(q, i);
  const auto f0 = refrod::edge_reference(refrod::v3(e0), r.t0, r.a0);
  const auto f1 = refrod::edge_reference(refrod::v3(e1), r.t1, r.a1);
  return refrod::reference_twist(f0.t, f0.a, f1.t, f1.a, r.twist);
}

double twist(const ReferenceRod& rod, std::span<const double> q, int i) {
  return q[rod.theta_dof(i)] - q[rod.theta_dof(i - 1)] + reference_twist(rod, q, i);
}

StrandGeometry strand_geometry(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  StrandGeometry g;
  g.vertices.resize(n + 1);
  g.directors.resize(n);
  for (int i = 0; i <= n; ++i) g.vertices[i] = vertex(q, i);
  for (int j = 0; j < n; ++j) g.directors[j] = to_vec(frame_at(rod, q, j).m1);
  g.rest_edge_length = rod.parameters().rest_edge_length;
  g.stiffness = rod.parameters().stiffness;
  return g;
}

std::vector<double> dofs_from_geometry(const ReferenceRod& rod, const std::vector<Vec3>& vertices,
                                       const std::vector<Vec3>& directors, double theta0_hint) {
  const int n = rod.edges();
  if (static_cast<int>(vertices.size()) != n + 1 || static_cast<int>(directors.size()) != n)
    throw std::invalid_argument("dofs_from_geometry: vertex or director count does not match the rod");
  std::vector<double> q(rod.num_dofs(), 0.0);
  for (int i = 0; i <= n; ++i)
    for (int r = 0; r < 3; ++r) q[3 * i + r] = vertices[i][r];
  // With theta = 0 the frame's m1 is a^j and m2 is b^j = t^j x a^j.
  for (int j = 0; j < n; ++j) {
    const auto f = frame_at(rod, q, j);
    const double raw = std::atan2(directors[j].dot(to_vec(f.m2)), directors[j].dot(to_vec(f.m1)));
    // tau_j = theta^j - theta^{j-1} + m_j lands in [-pi, pi]; m_j does not depend on theta.
    q[rod.theta_dof(j)] = j == 0 ? unwrap(raw, theta0_hint)
                                 : unwrap(raw, q[rod.theta_dof(j - 1)] - reference_twist(rod, q, j));
  }
  return q;
}

ReferenceFrames reference_frames_at(const ReferenceRod& rod, std::span<const double> q) {
  const int n = rod.edges();
  ReferenceFrames f;
  f.tangent.resize(n), f.director.resize(n);
  f.twist.assign(n + 1, 0.0);
  for (int j = 0; j < n; ++j) {
    const auto fr = frame_at(rod, q, j);
    const Vec3 t = to_vec(fr.t);
    f.tangent[j] = t;
    f.director[j] = (to_vec(fr.a) - to_vec(fr.a).dot(t) * t).normalized();
  }
  for (int i = 1; i < n; ++i) f.twist[i] = reference_twist(rod, q, i);
  return f;
}

}  // namespace iss
