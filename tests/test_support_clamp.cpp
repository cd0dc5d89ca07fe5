// The support clamp (ClampRule::Support, docs/accuracy.md "Clamps"): its boundary stencils against
// finite differences in every parametrisation, against exact energies, and in the pipeline.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

#include "fd.hpp"
#include "iss/free_energy.hpp"
#include "iss/reference_rod.hpp"
#include "iss/stage_problem.hpp"

using namespace iss;
using namespace iss::test;

namespace {

// A random strand with random support frames at both ends (tilted against its end edges, so that
// every term of the stencils is non-zero).
RandomRod random_clamped_rod(int edges, unsigned seed, SectionStiffness k = {3.0, 1.0, 2.0}) {
  RandomRod rr = random_rod(edges, seed, k);
  std::mt19937 rng(seed + 1000);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  RodState s;
  evaluate_state(rr.rod, rr.q, s);
  auto frame = [&](const Vec3& t) {
    const Vec3 T = (t + 0.3 * Vec3(U(rng), U(rng), U(rng))).normalized();
    const Vec3 M = T.cross(Vec3(U(rng), U(rng), U(rng))).normalized();
    return SupportFrame{T, M};
  };
  RodParameters p = rr.rod.parameters();
  p.start_support = frame(s.t[0]);
  p.end_support = frame(s.t[edges - 1]);
  return {BishopRod(p), rr.q};
}

double bishop_energy(const BishopRod& rod, std::span<const double> q) {
  RodState s;
  evaluate_state(rod, q, s);
  return energy(rod, s).total();
}

}  // namespace

TEST_CASE("support stencils: the Bishop gradient matches finite differences", "[derivatives][clamp]") {
  for (SectionStiffness k : {SectionStiffness{3, 1, 2}, SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0},
                             SectionStiffness{0, 0, 1}, SectionStiffness{13500.0, 21.6, 33.2308}}) {
    for (int n : {2, 3, 21}) {
      INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta << " edges " << n);
      const auto rr = random_clamped_rod(n, 5 + n, k);
      RodState s;
      evaluate_state(rr.rod, rr.q, s);
      std::vector<double> g(rr.rod.num_dofs());
      const auto E = energy_and_gradient(rr.rod, s, g);
      CHECK(E.total() == Approx(energy(rr.rod, s).total()).epsilon(1e-14));
      // The stencils change the energy: the test sees them.
      RodParameters bare = rr.rod.parameters();
      bare.start_support.reset(), bare.end_support.reset();
      CHECK(std::abs(E.total() - bishop_energy(BishopRod(bare), rr.q)) > 1e-3 * std::abs(E.total()));
      auto f = [&](std::span<const double> q, std::span<double> out) { out[0] = bishop_energy(rr.rod, q); };
      CHECK(fd_relative_error(f, rr.q, 1, g) <= 1e-6);
    }
  }
}

TEST_CASE("support stencils: least-squares residuals give the energy, their Jacobian finite differences",
          "[derivatives][clamp]") {
  for (int n : {3, 21}) {
    INFO("edges " << n);
    const auto rr = random_clamped_rod(n, 17);
    const int m = rod_residual_count(rr.rod), nd = rr.rod.num_dofs();
    CHECK(m == 5 * (n - 1) + 10);
    RodState s;
    evaluate_state(rr.rod, rr.q, s);
    std::vector<double> r(m), J;
    rod_residuals(rr.rod, s, r);
    double half = 0;
    for (double v : r) half += 0.5 * v * v;
    CHECK(half == Approx(energy(rr.rod, s).total()).epsilon(1e-13));
    rod_residual_jacobian_dense(rr.rod, s, J);
    auto f = [&](std::span<const double> q, std::span<double> out) {
      RodState st;
      evaluate_state(rr.rod, q, st);
      rod_residuals(rr.rod, st, out);
    };
    CHECK(fd_relative_error(f, rr.q, m, J) <= 1e-6);
    CHECK(static_cast<int>(J.size()) == m * nd);
  }
}

TEST_CASE("support stencils: the geometry's energy equals the Bishop energy", "[exact][clamp]") {
  for (int n : {2, 5, 21}) {
    const auto rr = random_clamped_rod(n, 29);
    RodState s;
    evaluate_state(rr.rod, rr.q, s);
    const auto E = energy(rr.rod, s), Eg = geometry_energy(strand_geometry(rr.rod, s));
    CHECK(Eg.bending == Approx(E.bending).epsilon(1e-12));
    CHECK(Eg.twisting == Approx(E.twisting).epsilon(1e-12));
  }
}

TEST_CASE("support clamp: a straight strand twisted uniformly has the continuum energy at every edge count",
          "[exact][clamp]") {
  // Twist Phi between supports L apart: the continuum energy is beta Phi^2 / (2 L). The support
  // stencils' half Voronoi lengths make the discrete optimum tau_i proportional to l-bar_i, and its
  // energy beta Phi^2 / sum(l-bar) = beta Phi^2 / (2 L) exactly, where the paper's end-edge clamp
  // gives beta Phi^2 / (2 (L - e-bar)).
  for (int n : {2, 4, 21, 200}) {
    const double L = 2.7, eb = L / n, Phi = 1.3, beta = 7.0;
    RodParameters p{n, eb, {5.0, 2.0, beta}, Vec3::UnitX(), Vec3::UnitY()};
    p.start_support = SupportFrame{Vec3::UnitX(), Vec3::UnitY()};
    p.end_support = SupportFrame{Vec3::UnitX(), Vec3(0, std::cos(Phi), std::sin(Phi))};
    BishopRod rod(p);
    std::vector<double> q(rod.num_dofs());
    for (int i = 0; i <= n; ++i) q[3 * i] = i * eb;
    // The optimum: the twist of the support's half edge is half an interior vertex's.
    for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = Phi * (j + 0.5) / n;
    RodState s;
    evaluate_state(rod, q, s);
    std::vector<double> g(rod.num_dofs());
    const auto E = energy_and_gradient(rod, s, g);
    INFO("edges " << n);
    CHECK(E.bending == Approx(0.0).margin(1e-14));
    CHECK(E.twisting == Approx(beta * Phi * Phi / (2.0 * L)).epsilon(1e-13));
    for (int j = 0; j < n; ++j) CHECK(g[rod.theta_dof(j)] == Approx(0.0).margin(1e-12));  // a stationary point
  }
}

namespace {

// The reference-frame rod of a clamped random strand (fd.hpp's reference_case).
ReferenceCase clamped_reference_case(int n, unsigned seed, SectionStiffness k = {3.0, 1.0, 2.0}) {
  return reference_case(random_clamped_rod(n, seed, k), seed + 77);
}

double step(int edges) { return std::min(1e-6, 2e-5 / edges); }

}  // namespace

TEST_CASE("support stencils: the reference-frame energy, gradient and Hessian", "[derivatives][clamp]") {
  for (SectionStiffness k : {SectionStiffness{3, 1, 2}, SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0},
                             SectionStiffness{0, 0, 1}, SectionStiffness{13500.0, 21.6, 33.2308}}) {
    for (int n : {2, 3, 21}) {
      INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta << " edges " << n);
      const ReferenceCase c = clamped_reference_case(n, 41 + n, k);
      // The same geometry has the Bishop rod's energy.
      CHECK(energy(c.rod, c.q).total() == Approx(bishop_energy(c.rr.rod, c.rr.q)).epsilon(1e-12));
      const int nd = c.rod.num_dofs();
      std::vector<double> g(nd), g2(nd), h(c.rod.hessian_structure().size());
      energy_and_gradient(c.rod, c.q, g);
      auto f = [&](std::span<const double> x, std::span<double> out) { out[0] = energy(c.rod, x).total(); };
      CHECK(fd_relative_error(f, c.q, 1, g, step(n)) <= 1e-6);
      energy_gradient_hessian(c.rod, c.q, g2, h);
      double d = 0, s = 0;
      for (int a = 0; a < nd; ++a) d = std::max(d, std::abs(g[a] - g2[a])), s = std::max(s, std::abs(g[a]));
      CHECK(d <= 1e-13 * s);
      std::vector<double> H(static_cast<size_t>(nd) * nd, 0.0);
      const auto& S = c.rod.hessian_structure();
      for (size_t e = 0; e < S.size(); ++e) {
        H[static_cast<size_t>(S[e].row) * nd + S[e].col] += h[e];
        if (S[e].row != S[e].col) H[static_cast<size_t>(S[e].col) * nd + S[e].row] += h[e];
      }
      auto grad = [&](std::span<const double> x, std::span<double> out) { energy_and_gradient(c.rod, x, out); };
      CHECK(fd_relative_error(grad, c.q, nd, H, step(n)) <= 1e-6);
      // add_energy_hessian, as the stage problems assemble, gives the same entries.
      std::vector<int> slot(S.size());
      std::iota(slot.begin(), slot.end(), 0);
      std::vector<double> h2(S.size(), 0.0);
      add_energy_hessian(c.rod, c.q, 1.0, slot, h2);
      for (size_t e = 0; e < S.size(); ++e) CHECK(h2[e] == Approx(h[e]).margin(1e-13 * (1 + std::abs(h[e]))));
    }
  }
}

TEST_CASE("support stencils: the edge-vector energy, gradient and Hessian", "[derivatives][clamp]") {
  for (int n : {2, 3, 21}) {
    INFO("edges " << n);
    const ReferenceCase c = clamped_reference_case(n, 61 + n, {13500.0, 21.6, 33.2308});
    const auto qe = edge_form(c.rod, c.q);
    const int m = edge_form_size(c.rod);
    CHECK(energy_in_edges(c.rod, qe).total() == Approx(energy(c.rod, c.q).total()).epsilon(1e-13));
    std::vector<double> g(m);
    energy_gradient_in_edges(c.rod, qe, g);
    auto f = [&](std::span<const double> x, std::span<double> out) { out[0] = energy_in_edges(c.rod, x).total(); };
    CHECK(fd_relative_error(f, qe, 1, g, step(n)) <= 1e-6);
    // The stencils' Hessians, assembled: local (e^{i-1}, e^i, theta^{i-1}, theta^i).
    std::vector<double> H(static_cast<size_t>(m) * m, 0.0), gs(m, 0.0);
    const RodEnergy E = for_each_edge_stencil(c.rod, qe, [&](int i, const EdgeStencil& st) {
      const std::array<int, 8> v{3 * (i - 1), 3 * (i - 1) + 1, 3 * (i - 1) + 2, 3 * i, 3 * i + 1, 3 * i + 2,
                                 3 * n + i - 1, 3 * n + i};
      for (int a = 0; a < 8; ++a) {
        gs[v[a]] += st.gradient[a];
        for (int b = 0; b < 8; ++b) H[static_cast<size_t>(v[a]) * m + v[b]] += st.hessian(a, b);
      }
    });
    CHECK(E.total() == Approx(energy_in_edges(c.rod, qe).total()).epsilon(1e-13));
    for (int a = 0; a < m; ++a) CHECK(gs[a] == Approx(g[a]).margin(1e-12 * (1 + std::abs(g[a]))));
    auto grad = [&](std::span<const double> x, std::span<double> out) { energy_gradient_in_edges(c.rod, x, out); };
    CHECK(fd_relative_error(grad, qe, m, H, step(n)) <= 1e-6);
    // A structure pass visits the same stencils in the same order, with and without the supports.
    RodParameters bare = c.rod.parameters();
    bare.start_support.reset(), bare.end_support.reset();
    for (const ReferenceRod& rod : {c.rod, ReferenceRod(bare, c.rod.frames())}) {
      std::vector<int> evaluated, listed;
      for_each_edge_stencil(rod, qe, [&](int i, const EdgeStencil&) { evaluated.push_back(i); });
      for_each_edge_stencil_vertex(rod, [&](int i) { listed.push_back(i); });
      CHECK(listed == evaluated);
      CHECK(listed.size() == static_cast<size_t>(n - 1 + (rod.parameters().start_support ? 2 : 0)));
    }
  }
}
