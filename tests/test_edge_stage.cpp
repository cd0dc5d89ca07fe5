// The stage in edge-vector unknowns is the same stage as the Bishop one: same energy, same
// constraints (plus the closures of its clamps), exact derivatives.
#include <catch2/catch.hpp>

#include "case_study_stages.hpp"
#include "fd.hpp"
#include "iss/edge_stage_problem.hpp"

using namespace iss;
using namespace iss::test;

TEST_CASE("edge-vector stage: same energy and constraints as the Bishop stage at the same geometry", "[edge-stage]") {
  const CrossingPoint point = GENERATE(CrossingPoint::NearestVertex, CrossingPoint::Interpolated);
  INFO("crossing point " << to_string(point));
  CaseStudyStages S{point};
  for (const auto [k, f] : stage_forms()) {
    INFO(to_string(k) << " " << to_string(f));
    auto bp = S.make(k, f);
    EdgeStageProblem ep(bp);
    REQUIRE(ep.bishop_rows() == bp.num_constraints());
    // Closures: stage I one per strand (vertex n), stages II and III one per strand (n-1 from 1).
    REQUIRE(ep.num_constraints() == bp.num_constraints() + 9);
    // At the start the closures hold and the two stages are the same point.
    std::vector<double> x0(ep.num_variables()), xb0(bp.num_variables());
    ep.start_point(x0);
    bp.start_point(xb0);
    CHECK(ep.energy(x0) == Approx(bp.energy(xb0)).epsilon(1e-12));
    std::vector<double> c0(ep.num_constraints());
    ep.constraints(x0, c0);
    for (int r = ep.bishop_rows(); r < ep.num_constraints(); ++r) CHECK(std::abs(c0[r]) <= 1e-14);
    // Away from the start, through the geometry: the Bishop rows at the full geometry (its last
    // clamped vertices where the edges put them) and the closures' offsets of those vertices.
    const auto x = near_start(ep, 4, 0.01);
    const auto qb = ep.bishop_full_point(x);
    SystemState st;
    evaluate_state(bp.system(), qb, st);
    double Eb = 0;
    for (size_t r = 0; r < st.rods.size(); ++r) Eb += iss::energy(bp.system().rods[r], st.rods[r]).total();
    CHECK(ep.energy(x) == Approx(Eb).epsilon(1e-11));
    std::vector<double> ce(ep.num_constraints()), cb(bp.num_constraints());
    ep.constraints(x, ce);
    bp.constraint_set().evaluate(bp.system(), st, cb);
    for (int i = 0; i < bp.num_constraints(); ++i) CHECK(ce[i] == Approx(cb[i]).margin(1e-9));
    const auto qf = bp.fixed_values();
    int row = ep.bishop_rows();
    for (size_t r = 0; r < st.rods.size(); ++r) {
      const int n = bp.system().rods[r].edges(), off = bp.system().offset[r];
      const int a = k == StageKind::Elastica ? 0 : 1, b = k == StageKind::Elastica ? n : n - 1;
      for (int c = 0; c < 3; ++c, ++row) {
        const double moved = qb[off + 3 * b + c] - qb[off + 3 * a + c];
        const double clamped = qf[off + 3 * b + c] - qf[off + 3 * a + c];
        CHECK(ce[row] == Approx(moved - clamped).margin(1e-12));
      }
    }
    // Back from the Bishop geometry to the same point.
    const auto x2 = ep.point_from_bishop(qb);
    for (size_t i = 0; i < x.size(); ++i) CHECK(x2[i] == Approx(x[i]).margin(1e-12));
  }
}

TEST_CASE("edge-vector stage: gradient, Jacobian and Hessian of the Lagrangian match finite differences",
          "[edge-stage]") {
  const CrossingPoint point = GENERATE(CrossingPoint::NearestVertex, CrossingPoint::Interpolated);
  INFO("crossing point " << to_string(point));
  CaseStudyStages S{point};
  for (const auto [k, f] : stage_forms()) {
    auto bp = S.make(k, f);
    EdgeStageProblem p(bp);
    const int m = p.num_constraints();
    const auto x = near_start(p, 6, 0.005);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    std::vector<double> lambda(m);
    for (auto& l : lambda) l = 100 * U(rng);
    INFO(to_string(k) << " " << to_string(f));
    check_lagrangian_derivatives(p, x, 0.7, lambda, 1e-6);
  }
}
