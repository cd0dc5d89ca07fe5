// The time-parallel (reference-frame) parametrisation: energy against the parametrisation-free
// energy and the Bishop model, gradient and Hessian against finite differences, constraints, banded
// sparsity, conversions.
#include <catch2/catch.hpp>

#include <numbers>
#include <set>

#include "iss/constraints.hpp"
#include "fd.hpp"
#include "iss/free_energy.hpp"
#include "iss/reference_rod.hpp"
#include "problems.hpp"

using namespace iss;
using namespace iss::test;

namespace {

constexpr double kPi = std::numbers::pi;

RodState bishop_state(const BishopRod& rod, const std::vector<double>& q) {
  RodState s;
  evaluate_state(rod, q, s);
  return s;
}

// A reference rod whose frames come from a Bishop state near (not at) the evaluation point, and its
// DOFs for the same geometry as the Bishop rod at rr.q.
using Case = ReferenceCase;
Case make_case(int n, unsigned seed, SectionStiffness k = {3.0, 1.0, 2.0}) {
  return reference_case(random_rod(n, seed, k), seed + 1000);
}

// Central-difference step: fd.hpp's 1e-6, smaller for short edges, where the truncation error
// (relative ~ (h / e-bar)^2) would otherwise reach 3e-7 at 200 edges and hide errors of that size.
double fd_step(int edges) { return std::min(1e-6, 2e-5 / edges); }

double relative(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

double gradient_error(const ReferenceRod& rod, const std::vector<double>& q) {
  std::vector<double> g(rod.num_dofs());
  energy_and_gradient(rod, q, g);
  auto f = [&](std::span<const double> x, std::span<double> out) { out[0] = energy(rod, x).total(); };
  return fd_relative_error(f, q, 1, g, fd_step(rod.edges()));
}

// Dense symmetric Hessian from the lower-triangle triplets.
std::vector<double> dense_hessian(const ReferenceRod& rod, const std::vector<double>& q) {
  const int n = rod.num_dofs();
  std::vector<double> g(n), h(rod.hessian_structure().size()), H(static_cast<size_t>(n) * n, 0.0);
  energy_gradient_hessian(rod, q, g, h);
  const auto& S = rod.hessian_structure();
  for (size_t k = 0; k < S.size(); ++k) {
    H[static_cast<size_t>(S[k].row) * n + S[k].col] += h[k];
    if (S[k].row != S[k].col) H[static_cast<size_t>(S[k].col) * n + S[k].row] += h[k];
  }
  return H;
}

double hessian_error(const ReferenceRod& rod, const std::vector<double>& q) {
  const int n = rod.num_dofs();
  auto f = [&](std::span<const double> x, std::span<double> out) { energy_and_gradient(rod, x, out); };
  return fd_relative_error(f, q, n, dense_hessian(rod, q), fd_step(rod.edges()));
}

// Which vertex a DOF belongs to (x_a -> a), or for theta^j the edge's first vertex j.
int dof_site(const ReferenceRod& rod, int d, bool& is_theta) {
  is_theta = d >= 3 * rod.num_vertices();
  return is_theta ? d - 3 * rod.num_vertices() : d / 3;
}

}  // namespace

TEST_CASE("reference-frame energy equals the geometry energy and the Bishop energy", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      INFO("edges " << n << " seed " << seed);
      const Case c = make_case(n, seed);
      const RodState sb = bishop_state(c.rr.rod, c.rr.q);
      const RodEnergy Eb = energy(c.rr.rod, sb);
      const RodEnergy E = energy(c.rod, c.q);
      const StrandGeometry g = strand_geometry(c.rod, c.q);
      const RodEnergy Eg = geometry_energy(g);
      CHECK(relative(E.total(), Eg.total()) <= 1e-12);
      CHECK(std::abs(E.bending - Eg.bending) <= 1e-12 * Eg.total());
      CHECK(std::abs(E.twisting - Eg.twisting) <= 1e-12 * Eg.total());
      CHECK(relative(E.total(), Eb.total()) <= 1e-12);
      // The same geometry: directors agree with the Bishop rod's, and mapping back gives its energy.
      double dmax = 0;
      for (int j = 0; j < n; ++j) dmax = std::max(dmax, (g.directors[j] - sb.m1[j]).norm());
      CHECK(dmax <= 1e-12);
      const auto qb = bishop_dofs_from_geometry(c.rr.rod, g.vertices, g.directors);
      CHECK(relative(energy(c.rr.rod, bishop_state(c.rr.rod, qb)).total(), E.total()) <= 1e-12);
      // Twist = discrete_twist of the material frames; the reference twist is really exercised.
      double terr = 0, mmax = 0;
      for (int i = 1; i < n; ++i) {
        const Vec3 t0 = (g.vertices[i] - g.vertices[i - 1]).normalized();
        const Vec3 t1 = (g.vertices[i + 1] - g.vertices[i]).normalized();
        terr = std::max(terr, std::abs(twist(c.rod, c.q, i) - discrete_twist(t0, t1, g.directors[i - 1], g.directors[i])));
        mmax = std::max(mmax, std::abs(reference_twist(c.rod, c.q, i)));
      }
      CHECK(terr <= 1e-12);
      CHECK(mmax > 1e-3);
    }
  }
}

TEST_CASE("reference-frame gradient matches finite differences", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      INFO("edges " << n << " seed " << seed);
      const Case c = make_case(n, seed);
      CHECK(gradient_error(c.rod, c.q) <= 1e-6);
      // The Hessian path returns the same gradient.
      std::vector<double> g1(c.rod.num_dofs()), g2(c.rod.num_dofs()), h(c.rod.hessian_structure().size());
      energy_and_gradient(c.rod, c.q, g1);
      energy_gradient_hessian(c.rod, c.q, g2, h);
      double d = 0, s = 0;
      for (size_t k = 0; k < g1.size(); ++k) d = std::max(d, std::abs(g1[k] - g2[k])), s = std::max(s, std::abs(g1[k]));
      CHECK(d <= 1e-13 * s);
    }
  }
  // Each energy term alone, and the case study's stiffness ratio.
  for (SectionStiffness k : {SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0}, SectionStiffness{0, 0, 1},
                             SectionStiffness{13500.0, 21.6, 33.2308}}) {
    for (int n : {4, 21}) {
      INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta << " edges " << n);
      const Case c = make_case(n, 11, k);
      CHECK(gradient_error(c.rod, c.q) <= 1e-6);
    }
  }
}

TEST_CASE("reference-frame Hessian matches finite differences of the gradient", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    if (n > kLargestFdStrand) continue;
    for (unsigned seed : {1u, 2u}) {
      INFO("edges " << n << " seed " << seed);
      const Case c = make_case(n, seed);
      CHECK(hessian_error(c.rod, c.q) <= 1e-6);
    }
  }
  for (SectionStiffness k : {SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0}, SectionStiffness{0, 0, 1},
                             SectionStiffness{13500.0, 21.6, 33.2308}}) {
    INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta);
    const Case c = make_case(21, 12, k);
    CHECK(hessian_error(c.rod, c.q) <= 1e-6);
  }
}

TEST_CASE("reference-frame Hessian is symmetric and banded", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    INFO("edges " << n);
    const Case c = make_case(n, 4);
    const auto& S = c.rod.hessian_structure();
    std::set<std::pair<int, int>> seen;
    bool lower = true, unique = true, banded = true, in_range = true;
    for (const auto& e : S) {
      lower = lower && e.row >= e.col;
      unique = unique && seen.insert({e.row, e.col}).second;
      in_range = in_range && e.col >= 0 && e.row < c.rod.num_dofs();
      bool tr, tc;
      const int a = dof_site(c.rod, e.row, tr), b = dof_site(c.rod, e.col, tc);
      // Vertices at most 2 apart; theta^j spans vertices j, j+1; so two thetas at most 1 apart and
      // a vertex and a theta within [j - 1, j + 2].
      if (!tr && !tc) banded = banded && std::abs(a - b) <= 2;
      if (tr && tc) banded = banded && std::abs(a - b) <= 1;
      if (tr && !tc) banded = banded && b >= a - 1 && b <= a + 2;
      if (!tr && tc) banded = banded && a >= b - 1 && a <= b + 2;
    }
    CHECK(lower);
    CHECK(unique);
    CHECK(in_range);
    CHECK(banded);
    // O(n): at most one stencil's 66 entries per interior vertex.
    CHECK(S.size() <= static_cast<size_t>(66) * (n - 1));
    // The jets store one triangle, so each stencil's Hessian is symmetric by construction; this
    // guards the unpacking and the map to the 11 DOFs. That the true Hessian is this symmetric
    // matrix is the finite-difference test's job: it compares both triangles of the full matrix.
    for (int i = 1; i < n; ++i) {
      const auto s = vertex_stencil(c.rod, c.q, i);
      const double scale = s.hessian.cwiseAbs().maxCoeff();
      CHECK((s.hessian - s.hessian.transpose()).cwiseAbs().maxCoeff() <= 1e-13 * scale);
    }
  }
}

TEST_CASE("reference frames at the evaluation point give the Bishop angles", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      INFO("edges " << n << " seed " << seed);
      const RandomRod rr = random_rod(n, seed);
      const RodState s = bishop_state(rr.rod, rr.q);
      const ReferenceRod rod(rr.rod.parameters(), reference_frames_from_bishop(s));
      const StrandGeometry g = strand_geometry(rr.rod, s);
      const auto q = dofs_from_geometry(rod, g.vertices, g.directors);
      double dth = 0, dx = 0, m = 0;
      for (int j = 0; j < n; ++j) dth = std::max(dth, std::abs(q[rod.theta_dof(j)] - rr.q[rr.rod.theta_dof(j)]));
      for (int k = 0; k < 3 * (n + 1); ++k) dx = std::max(dx, std::abs(q[k] - rr.q[k]));
      for (int i = 1; i < n; ++i) m = std::max(m, std::abs(reference_twist(rod, q, i)));
      CHECK(dth <= 1e-12);
      CHECK(dx == 0.0);
      CHECK(m <= 1e-12);
    }
  }
}

TEST_CASE("reference twist stays on its branch across pi", "[reference-rod]") {
  // Frames whose own reference twist is pi - 0.02 at every vertex; the angles are fixed at the
  // reference point and the vertices then moved: several reference twists pass pi, where atan2
  // alone would jump to -pi and put 2 pi into tau.
  int crossed = 0;
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    INFO("seed " << seed);
    const int n = 21;
    const RandomRod rr = random_rod(n, seed);
    const std::vector<double> qref = perturbed(rr, seed + 1000, 0.15);
    const RodState sref = bishop_state(rr.rod, qref);
    std::vector<Vec3> dirs(n);
    for (int j = 0; j < n; ++j) dirs[j] = rotate_about(sref.u[j], sref.t[j], j * (kPi - 0.02));
    ReferenceFrames f = make_reference_frames(sref.t, dirs);
    for (int i = 1; i < n; ++i) REQUIRE(f.twist[i] == Approx(kPi - 0.02).margin(1e-9));
    const ReferenceRod rod(rr.rod.parameters(), f);
    const StrandGeometry gref = strand_geometry(rr.rod, sref);
    std::vector<double> q = dofs_from_geometry(rod, gref.vertices, gref.directors);
    for (int k = 0; k < 3 * (n + 1); ++k) q[k] = rr.q[k];  // move the vertices, keep theta
    for (int i = 1; i < n; ++i) crossed += reference_twist(rod, q, i) > kPi;
    const RodEnergy E = energy(rod, q), Eg = geometry_energy(strand_geometry(rod, q));
    CHECK(relative(E.total(), Eg.total()) <= 1e-12);
    CHECK(gradient_error(rod, q) <= 1e-6);
    CHECK(hessian_error(rod, q) <= 1e-6);
  }
  CHECK(crossed >= 3);
}

TEST_CASE("reference frames must be orthonormal", "[reference-rod]") {
  const RandomRod rr = random_rod(4, 1);
  const RodState s = bishop_state(rr.rod, rr.q);
  ReferenceFrames f = reference_frames_from_bishop(s);
  CHECK_NOTHROW(ReferenceRod(rr.rod.parameters(), f));
  f.director[2] = (f.director[2] + 1e-6 * f.tangent[2]).normalized();
  CHECK_THROWS_AS(ReferenceRod(rr.rod.parameters(), f), std::invalid_argument);
}

TEST_CASE("re-basing the reference frames keeps angles, geometry and energy", "[reference-rod]") {
  for (int n : {4, 21, 200}) {
    INFO("edges " << n);
    const Case c = make_case(n, 5);
    const ReferenceRod rebased(c.rod.parameters(), reference_frames_at(c.rod, c.q));
    const StrandGeometry g0 = strand_geometry(c.rod, c.q), g1 = strand_geometry(rebased, c.q);
    double dmax = 0;
    for (int j = 0; j < n; ++j) dmax = std::max(dmax, (g0.directors[j] - g1.directors[j]).norm());
    CHECK(dmax <= 1e-12);
    CHECK(relative(energy(rebased, c.q).total(), energy(c.rod, c.q).total()) <= 1e-12);
    for (int i = 1; i < n; ++i) CHECK(reference_twist(rebased, c.q, i) == Approx(reference_twist(c.rod, c.q, i)).margin(1e-12));
    // And the same angles come back from the geometry.
    const auto q1 = dofs_from_geometry(rebased, g0.vertices, g0.directors, c.q[c.rod.theta_dof(0)]);
    double dth = 0;
    for (int j = 0; j < n; ++j) dth = std::max(dth, std::abs(q1[rebased.theta_dof(j)] - c.q[c.rod.theta_dof(j)]));
    CHECK(dth <= 1e-12);
  }
}

namespace {

// A constraint scattered onto the two strands' stacked DOFs (top first): value, gradient and
// Hessian of each row against finite differences, values against the Bishop model's blocks.
template <int R, int N, class Eval>
void check_constraint(const char* kind, Eval eval, const std::vector<double>& qfull, int top_dofs, double step) {
  const int n = static_cast<int>(qfull.size());
  auto col = [&](const LocalDof& d) { return d.strand * top_dofs + d.index; };
  auto split = [&](std::span<const double> x) { return std::make_pair(x.first(top_dofs), x.subspan(top_dofs)); };
  const auto [qt, qb] = split(qfull);
  const LocalConstraint<R, N> c0 = eval(qt, qb);
  std::vector<double> J(static_cast<size_t>(R) * n, 0.0);
  for (int r = 0; r < R; ++r)
    for (int a = 0; a < N; ++a) J[static_cast<size_t>(r) * n + col(c0.dofs[a])] += c0.gradient(r, a);
  auto f = [&](std::span<const double> x, std::span<double> out) {
    const auto [xt, xb] = split(x);
    const auto c = eval(xt, xb);
    for (int r = 0; r < R; ++r) out[r] = c.value[r];
  };
  INFO("constraint " << kind);
  CHECK(fd_relative_error(f, qfull, R, J, step) <= 1e-6);
  for (int r = 0; r < R; ++r) {
    INFO("row " << r);
    const auto& h = c0.hessian[r];
    const double scale = std::max(h.cwiseAbs().maxCoeff(), 1e-300);
    CHECK((h - h.transpose()).cwiseAbs().maxCoeff() <= 1e-13 * scale);
    std::vector<double> H(static_cast<size_t>(n) * n, 0.0);
    for (int a = 0; a < N; ++a)
      for (int b = 0; b < N; ++b) H[static_cast<size_t>(col(c0.dofs[a])) * n + col(c0.dofs[b])] += h(a, b);
    auto g = [&](std::span<const double> x, std::span<double> out) {
      const auto [xt, xb] = split(x);
      const auto c = eval(xt, xb);
      std::fill(out.begin(), out.end(), 0.0);
      for (int a = 0; a < N; ++a) out[col(c.dofs[a])] += c.gradient(r, a);
    };
    CHECK(fd_relative_error(g, qfull, n, H, step) <= 1e-6);
  }
}

// The same constraint's values in the Bishop model (constraints.hpp), at the same geometry.
std::vector<double> bishop_values(const RodSystem& sys, const std::vector<double>& qsys, const ConstraintBlock& b) {
  SystemState st;
  evaluate_state(sys, qsys, st);
  std::vector<double> c(b.rows());
  b.evaluate(sys, st, c);
  return c;
}

}  // namespace

TEST_CASE("reference-frame Hessian structure is the sorted union of the stencils", "[reference-rod]") {
  for (int n : {2, 3, 4, 5, 21, 200}) {
    INFO("edges " << n);
    const Case c = make_case(n, 4);
    const ReferenceRod& rod = c.rod;
    std::set<std::pair<int, int>> all;
    for (int i = 1; i < n; ++i) {
      const auto d = rod.stencil_dofs(i);
      for (int a = 0; a < 11; ++a)
        for (int b = 0; b <= a; ++b) all.insert({d[a], d[b]});
    }
    const std::vector<std::pair<int, int>> sorted(all.begin(), all.end());
    const auto& S = rod.hessian_structure();
    REQUIRE(S.size() == sorted.size());
    bool same = true;
    for (size_t e = 0; e < S.size(); ++e) same = same && S[e].row == sorted[e].first && S[e].col == sorted[e].second;
    CHECK(same);
    bool indexed = true;
    for (int i = 1; i < n; ++i) {
      const auto d = rod.stencil_dofs(i);
      const auto& idx = rod.stencil_structure_index(i);
      for (int a = 0; a < 11; ++a)
        for (int b = 0; b <= a; ++b) {
          const auto& e = S[idx[a * (a + 1) / 2 + b]];
          indexed = indexed && e.row == d[a] && e.col == d[b];
        }
    }
    CHECK(indexed);
  }
}

TEST_CASE("reference-frame constraints of lower order are the same numbers bit for bit", "[reference-rod]") {
  for (int n : {4, 21}) {
    INFO("edges " << n);
    const Case top = make_case(n, 21), bottom = make_case(n, 22);
    const ReferenceRod& rod = top.rod;
    const Vec3 dir = Vec3(0.3, -1.0, 0.5).normalized();
    auto agree = [](auto eval) {
      const auto full = eval(ConstraintOrder::Hessian);
      const auto grad = eval(ConstraintOrder::Gradient);
      const auto val = eval(ConstraintOrder::Value);
      CHECK((val.value.array() == full.value.array()).all());
      CHECK((grad.value.array() == full.value.array()).all());
      CHECK((grad.gradient.array() == full.gradient.array()).all());
    };
    for (int j : {0, n / 2, n - 1}) {
      INFO("edge " << j);
      agree([&](ConstraintOrder o) { return edge_length(rod, top.q, j, 1.0 / n, o); });
      agree([&](ConstraintOrder o) { return plane(rod, top.q, j, dir, o); });
      agree([&](ConstraintOrder o) { return end_frame_alignment(rod, top.q, j, dir, o); });
    }
    for (int p : {0, n / 2, n}) {
      INFO("top vertex " << p);
      agree([&](ConstraintOrder o) { return overlap_paper(rod, top.q, p, bottom.q, n / 2, 0.2, o); });
      agree([&](ConstraintOrder o) { return overlap_vector(rod, top.q, p, bottom.q, n / 2, 0.2, o); });
    }
  }
}

TEST_CASE("reference-frame constraints: derivatives and values", "[reference-rod]") {
  for (int n : {4, 5, 21, 200}) {
    if (n > kLargestFdStrand) continue;
    INFO("edges " << n);
    const Case top = make_case(n, 21), bottom = make_case(n, 22);
    std::vector<double> q = top.q;
    q.insert(q.end(), bottom.q.begin(), bottom.q.end());
    const int nt = top.rod.num_dofs();
    // The Bishop system at the same geometry.
    RodSystem sys;
    sys.add(top.rr.rod);
    sys.add(bottom.rr.rod);
    std::vector<double> qs = top.rr.q;
    qs.insert(qs.end(), bottom.rr.q.begin(), bottom.rr.q.end());
    const Vec3 dir = Vec3(0.3, -1.0, 0.5).normalized();
    const ReferenceRod& rod = top.rod;
    auto same = [](const auto& mine, const std::vector<double>& theirs) {
      double d = 0;
      for (size_t r = 0; r < theirs.size(); ++r) d = std::max(d, std::abs(mine[r] - theirs[r]));
      return d;
    };

    for (int j : {0, n / 2, n - 1}) {
      INFO("edge " << j);
      const double len = 1.0 / n;
      check_constraint<1, 6>(
          "edge_length", [&](auto qt, auto) { return edge_length(rod, qt, j, len); }, q, nt, fd_step(n));
      CHECK(same(edge_length(rod, top.q, j, len).value, bishop_values(sys, qs, *edge_length_constraint(0, j, len))) <= 1e-14);
      check_constraint<1, 6>(
          "plane", [&](auto qt, auto) { return plane(rod, qt, j, dir); }, q, nt, fd_step(n));
      CHECK(same(plane(rod, top.q, j, dir).value, bishop_values(sys, qs, *plane_constraint(0, j, dir))) <= 1e-14);
      CHECK(plane(rod, top.q, j, dir).hessian[0].cwiseAbs().maxCoeff() == 0.0);
      check_constraint<1, 7>(
          "end_frame_alignment", [&](auto qt, auto) { return end_frame_alignment(rod, qt, j, dir); }, q, nt, fd_step(n));
      CHECK(same(end_frame_alignment(rod, top.q, j, dir).value,
                 bishop_values(sys, qs, *end_frame_alignment_constraint(0, j, dir))) <= 1e-12);
    }
    for (int p : {0, 2, n / 2, n - 1, n}) {
      INFO("top vertex " << p);
      const int l = n / 2;
      const double d = 0.2;
      check_constraint<2, 10>(
          "overlap_paper", [&](auto qt, auto qb) { return overlap_paper(rod, qt, p, qb, l, d); }, q, nt, fd_step(n));
      check_constraint<3, 10>(
          "overlap_vector", [&](auto qt, auto qb) { return overlap_vector(rod, qt, p, qb, l, d); }, q, nt, fd_step(n));
      const OverlapSpec o{0, p, 1, l, d};
      CHECK(same(overlap_paper(rod, top.q, p, bottom.q, l, d).value, bishop_values(sys, qs, *overlap_paper_constraint(o))) <= 1e-12);
      CHECK(same(overlap_vector(rod, top.q, p, bottom.q, l, d).value, bishop_values(sys, qs, *overlap_vector_constraint(o))) <= 1e-12);
    }
    // Material points on the short strands only: 31 jet variables make the finite differences of
    // the 200-edge strand's full vector slow, and the kernel does not depend on n.
    for (double sigma : {0.5, 1.3, 0.5 * n + 0.71, n - 1.0, n - 0.5}) {
      if (n > 21) break;
      INFO("top material point " << sigma);
      const double sb = 0.5 * n + 0.37, d = 0.2;
      const ReferenceRod& brod = bottom.rod;
      check_constraint<2, 31>(
          "interpolated_overlap_paper",
          [&](auto qt, auto qb) { return interpolated_overlap_paper(rod, qt, sigma, brod, qb, sb, d); }, q, nt, fd_step(n));
      check_constraint<3, 31>(
          "interpolated_overlap_vector",
          [&](auto qt, auto qb) { return interpolated_overlap_vector(rod, qt, sigma, brod, qb, sb, d); }, q, nt, fd_step(n));
      const InterpolatedOverlapSpec o{0, sigma, 1, sb, d};
      CHECK(same(interpolated_overlap_paper(rod, top.q, sigma, brod, bottom.q, sb, d).value,
                 bishop_values(sys, qs, *interpolated_overlap_paper_constraint(o))) <= 1e-12);
      CHECK(same(interpolated_overlap_vector(rod, top.q, sigma, brod, bottom.q, sb, d).value,
                 bishop_values(sys, qs, *interpolated_overlap_vector_constraint(o))) <= 1e-12);
    }
  }
}

namespace {

// The energy Hessian assembled from the layered-AD stencils (vertex_stencil), dense, independent of
// the fast path that energy_gradient_hessian and add_energy_hessian take.
std::vector<double> dense_hessian_from_stencils(const ReferenceRod& rod, const std::vector<double>& q,
                                                std::vector<double>& grad, RodEnergy& E) {
  const int n = rod.num_dofs();
  std::vector<double> H(static_cast<size_t>(n) * n, 0.0);
  grad.assign(n, 0.0);
  E = {};
  for (int i = 1; i < rod.edges(); ++i) {
    const auto s = vertex_stencil(rod, q, i);
    E.bending += s.energy.bending;
    E.twisting += s.energy.twisting;
    const auto d = rod.stencil_dofs(i);
    for (int a = 0; a < 11; ++a) {
      grad[d[a]] += s.gradient[a];
      for (int b = 0; b < 11; ++b) H[static_cast<size_t>(d[a]) * n + d[b]] += s.hessian(a, b);
    }
  }
  return H;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace

TEST_CASE("fast energy Hessian equals the layered-AD stencils to rounding", "[reference-rod]") {
  // Bent, twisted strands with frames away from the evaluation point (reference twists of all
  // sizes), each energy term alone and the case study's stiffness ratio.
  for (SectionStiffness k : {SectionStiffness{3.0, 1.0, 2.0}, SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0},
                             SectionStiffness{0, 0, 1}, SectionStiffness{13500.0, 21.6, 33.2308}}) {
    for (int n : {2, 3, 5, 21, 200}) {
      for (unsigned seed : {1u, 7u, 31u}) {
        INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta << " edges " << n << " seed " << seed);
        const Case c = make_case(n, seed, k);
        std::vector<double> g_ref;
        RodEnergy E_ref;
        const std::vector<double> H_ref = dense_hessian_from_stencils(c.rod, c.q, g_ref, E_ref);
        const double scale = max_abs(H_ref);
        REQUIRE(scale > 0);
        // energy_gradient_hessian.
        const std::vector<double> H = dense_hessian(c.rod, c.q);
        CHECK(max_abs_diff(H, H_ref) <= 1e-12 * scale);
        std::vector<double> g(c.rod.num_dofs()), h(c.rod.hessian_structure().size());
        const RodEnergy E = energy_gradient_hessian(c.rod, c.q, g, h);
        CHECK(max_abs_diff(g, g_ref) <= 1e-12 * max_abs(g_ref));
        CHECK(std::abs(E.bending - E_ref.bending) <= 1e-12 * E_ref.total());
        CHECK(std::abs(E.twisting - E_ref.twisting) <= 1e-12 * E_ref.total());
        // add_energy_hessian: scaled, into reversed slots, every fifth entry dropped, on top of 1.
        const size_t m = h.size();
        std::vector<int> slot(m);
        for (size_t e = 0; e < m; ++e) slot[e] = e % 5 == 3 ? -1 : static_cast<int>(m - 1 - e);
        std::vector<double> out(m, 1.0);
        const RodEnergy E2 = add_energy_hessian(c.rod, c.q, -0.7, slot, out);
        double d = 0;
        for (size_t e = 0; e < m; ++e) d = std::max(d, std::abs(out[m - 1 - e] - (slot[e] < 0 ? 1.0 : 1.0 - 0.7 * h[e])));
        CHECK(d <= 1e-14 * scale);
        CHECK(E2.total() == E.total());
      }
    }
  }
}
