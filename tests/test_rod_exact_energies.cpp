// Energies against exact values, and the invariances the model must have.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "fd.hpp"
#include "iss/free_energy.hpp"

using namespace iss;
using namespace iss::test;

TEST_CASE("straight strand with uniform twist has E_twist = beta Phi^2 / (2 (n-1) e-bar)", "[exact]") {
  for (int n : {4, 21, 200}) {
    const double eb = 0.3, Phi = 1.3;
    BishopRod rod({n, eb, {5.0, 2.0, 7.0}, Vec3::UnitX(), Vec3::UnitY()});
    std::vector<double> q(rod.num_dofs());
    for (int i = 0; i <= n; ++i) q[3 * i] = i * eb;
    for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = Phi * j / (n - 1);
    RodState s;
    evaluate_state(rod, q, s);
    const auto E = energy(rod, s);
    CHECK(E.bending == Approx(0.0).margin(1e-14));
    CHECK(E.twisting == Approx(7.0 * Phi * Phi / (2.0 * (n - 1) * eb)).epsilon(1e-13));
    CHECK(geometry_energy(strand_geometry(rod, s)).twisting == Approx(E.twisting).epsilon(1e-12));
  }
}

TEST_CASE("planar circular arc has E_bend = (n-1) B2 (2 tan(phi/2))^2 / (2 e-bar)", "[exact]") {
  for (int n : {4, 21, 200}) {
    const double eb = 0.25, phi = 2.0 / n, B2 = 21.6;
    // Edges of length e-bar turning by phi about +y: bending about the soft axis (m1 = y, in-plane).
    BishopRod rod({n, eb, {13500.0, B2, 33.0}, Vec3::UnitX(), Vec3::UnitY()});
    std::vector<double> q(rod.num_dofs(), 0.0);
    Vec3 x = Vec3::Zero();
    for (int i = 0; i <= n; ++i) {
      for (int r = 0; r < 3; ++r) q[3 * i + r] = x[r];
      const double a = i * phi;
      x += eb * Vec3(std::cos(a), 0.0, -std::sin(a));
    }
    RodState s;
    evaluate_state(rod, q, s);
    const auto E = energy(rod, s);
    const double kb = 2.0 * std::tan(phi / 2.0);
    CHECK(E.bending == Approx((n - 1) * B2 * kb * kb / (2.0 * eb)).epsilon(1e-12));
    CHECK(E.twisting == Approx(0.0).margin(1e-20));
    // Turning the panel on edge by 90 degrees makes the same arc bend about the stiff axis.
    for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = std::numbers::pi / 2;
    evaluate_state(rod, q, s);
    CHECK(energy(rod, s).bending == Approx((n - 1) * 13500.0 * kb * kb / (2.0 * eb)).epsilon(1e-12));
  }
}

TEST_CASE("energies are invariant under rigid motions", "[exact]") {
  for (int n : {5, 21}) {
    auto rr = random_rod(n, 31);
    RodState s;
    evaluate_state(rr.rod, rr.q, s);
    const auto g0 = strand_geometry(rr.rod, s);
    const auto E0 = geometry_energy(g0);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    const Vec3 shift(4.0, -2.0, 9.0);
    StrandGeometry g1 = g0;
    for (auto& v : g1.vertices) v = R * v + shift;
    for (auto& d : g1.directors) d = R * d;
    const auto E1 = geometry_energy(g1);
    CHECK(E1.bending == Approx(E0.bending).epsilon(1e-12));
    CHECK(E1.twisting == Approx(E0.twisting).epsilon(1e-12));
    // The Bishop energy too, with the reference frame moved along.
    auto p = rr.rod.parameters();
    p.reference_tangent = R * p.reference_tangent;
    p.reference_director = R * p.reference_director;
    BishopRod moved(p);
    auto q1 = rr.q;
    for (int i = 0; i <= n; ++i) {
      Vec3 x = R * Vec3(q1[3 * i], q1[3 * i + 1], q1[3 * i + 2]) + shift;
      for (int r = 0; r < 3; ++r) q1[3 * i + r] = x[r];
    }
    RodState s1;
    evaluate_state(moved, q1, s1);
    CHECK(energy(moved, s1).total() == Approx(energy(rr.rod, s).total()).epsilon(1e-12));
  }
}

TEST_CASE("Bishop-theta energy equals the parametrisation-free energy of the same geometry", "[exact]") {
  for (int n : {4, 5, 21, 200}) {
    auto rr = random_rod(n, 41);
    RodState s;
    evaluate_state(rr.rod, rr.q, s);
    const auto Eb = energy(rr.rod, s);
    const auto Ef = geometry_energy(strand_geometry(rr.rod, s));
    INFO("edges " << n);
    CHECK(Ef.bending == Approx(Eb.bending).epsilon(1e-12));
    CHECK(Ef.twisting == Approx(Eb.twisting).epsilon(1e-12));
    // And the angles recovered from the geometry reproduce the point.
    const auto q = bishop_dofs_from_geometry(rr.rod, s.x, s.m1);
    for (int j = 0; j < n; ++j) CHECK(q[rr.rod.theta_dof(j)] == Approx(rr.q[rr.rod.theta_dof(j)]).margin(1e-12));
  }
}
