// Every analytic derivative of the Bishop-frame model against central finite differences.
#include <catch2/catch.hpp>

#include "iss/constraints.hpp"
#include "fd.hpp"

using namespace iss;
using namespace iss::test;

namespace {

double energy_gradient_error(const RandomRod& rr) {
  RodState s;
  std::vector<double> g(rr.rod.num_dofs());
  evaluate_state(rr.rod, rr.q, s);
  energy_and_gradient(rr.rod, s, g);
  auto f = [&](std::span<const double> q, std::span<double> out) {
    RodState st;
    evaluate_state(rr.rod, q, st);
    out[0] = energy(rr.rod, st).total();
  };
  return fd_relative_error(f, rr.q, 1, g);
}

// Dense Jacobian of one constraint block on a one- or two-rod system.
double block_jacobian_error(const RodSystem& sys, const ConstraintBlock& b, const std::vector<double>& q) {
  const int n = sys.num_dofs, m = b.rows();
  SystemState st;
  evaluate_state(sys, q, st);
  const auto S = b.structure(sys);
  std::vector<double> vals(S.size()), J(static_cast<size_t>(m) * n, 0.0);
  b.jacobian(sys, st, vals);
  for (size_t k = 0; k < S.size(); ++k) J[static_cast<size_t>(S[k].row) * n + S[k].col] += vals[k];
  auto f = [&](std::span<const double> x, std::span<double> c) {
    SystemState s2;
    evaluate_state(sys, x, s2);
    b.evaluate(sys, s2, c);
  };
  return fd_relative_error(f, q, m, J);
}

}  // namespace

TEST_CASE("energy gradient matches finite differences on random strands", "[derivatives]") {
  for (int n : {4, 5, 21, 200}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      INFO("edges " << n << " seed " << seed);
      CHECK(energy_gradient_error(random_rod(n, seed)) <= 1e-6);
    }
  }
}

TEST_CASE("energy gradient matches finite differences with the case-study stiffness ratio", "[derivatives]") {
  for (int n : {4, 21, 200}) {
    INFO("edges " << n);
    CHECK(energy_gradient_error(random_rod(n, 7, {13500.0, 21.6, 33.2308})) <= 1e-6);
  }
}

TEST_CASE("energy gradient matches finite differences for each energy term alone", "[derivatives]") {
  // One stiffness at a time, so no term can hide behind a larger one.
  for (SectionStiffness k : {SectionStiffness{1, 0, 0}, SectionStiffness{0, 1, 0}, SectionStiffness{0, 0, 1}}) {
    for (int n : {4, 21}) {
      INFO("B1 " << k.B1 << " B2 " << k.B2 << " beta " << k.beta << " edges " << n);
      CHECK(energy_gradient_error(random_rod(n, 11, k)) <= 1e-6);
    }
  }
}

TEST_CASE("every constraint Jacobian matches finite differences", "[derivatives]") {
  for (int n : {4, 5, 21, 200}) {
    if (n > kLargestFdStrand) continue;
    auto a = random_rod(n, 21), c = random_rod(n, 22);
    RodSystem sys;
    sys.add(a.rod);
    sys.add(c.rod);
    std::vector<double> q = a.q;
    q.insert(q.end(), c.q.begin(), c.q.end());
    const Vec3 dir = Vec3(0.3, -1.0, 0.5).normalized();
    std::vector<std::unique_ptr<ConstraintBlock>> blocks;
    blocks.push_back(edge_length_constraint(0, n / 2, 1.0 / n));
    blocks.push_back(fixed_vertex_constraint(1, 1, Vec3(0.1, 0.2, 0.3)));
    blocks.push_back(plane_constraint(0, n - 1, dir));
    blocks.push_back(end_frame_alignment_constraint(0, n - 1, dir));
    blocks.push_back(end_frame_alignment_constraint(1, 0, dir));
    for (int j : {2, n / 2, n}) {
      OverlapSpec o{0, j, 1, n / 2, 0.2};
      blocks.push_back(overlap_paper_constraint(o));
      blocks.push_back(overlap_vector_constraint(o));
    }
    // Material points at the first and last edge midpoints, inside edges, and on a vertex (the short
    // strands: the kernel does not depend on n, and each block's finite differences span the system).
    for (double sigma : {0.5, 1.3, 0.5 * n + 0.71, n - 1.0, n - 0.5}) {
      if (n > 21) break;
      const InterpolatedOverlapSpec o{0, sigma, 1, 0.5 * n + 0.37, 0.2};
      blocks.push_back(interpolated_overlap_paper_constraint(o));
      blocks.push_back(interpolated_overlap_vector_constraint(o));
    }
    for (const auto& b : blocks) {
      INFO("edges " << n << " constraint " << b->kind());
      CHECK(block_jacobian_error(sys, *b, q) <= 1e-6);
    }
  }
}

TEST_CASE("holonomy gradient of the Bishop frame matches finite differences", "[derivatives]") {
  // Checked through the twist-sensitive functional m1^j . w for a fixed w, edge j late in the strand.
  auto rr = random_rod(21, 5);
  const int j = 19;
  const Vec3 w(0.2, -0.7, 0.4);
  RodState s;
  evaluate_state(rr.rod, rr.q, s);
  std::vector<double> g(rr.rod.num_dofs(), 0.0);
  add_frame_functional_gradient(rr.rod, s, j, w, Vec3::Zero(), Vec3::Zero(), 1.0, g);
  auto f = [&](std::span<const double> q, std::span<double> out) {
    RodState st;
    evaluate_state(rr.rod, q, st);
    out[0] = st.m1[j].dot(w);
  };
  CHECK(fd_relative_error(f, rr.q, 1, g) <= 1e-6);
}
