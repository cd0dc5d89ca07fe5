// The reference-frame stage problem is the same stage as the Bishop one, with an exact Hessian.
#include <catch2/catch.hpp>

#include "case_study_stages.hpp"
#include "fd.hpp"
#include "iss/reference_stage_problem.hpp"

using namespace iss;
using namespace iss::test;

TEST_CASE("reference-frame stage: same energy and constraints as the Bishop stage at the same geometry",
          "[reference-stage]") {
  const CrossingPoint point = GENERATE(CrossingPoint::NearestVertex, CrossingPoint::Interpolated);
  INFO("crossing point " << to_string(point));
  CaseStudyStages S{point};
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    auto bp = S.make(k, OverlapForm::Vector);
    ReferenceStageProblem rp(bp);
    REQUIRE(rp.num_variables() == bp.num_variables());
    REQUIRE(rp.num_constraints() == bp.num_constraints());
    // Move away from where the frames were taken, then compare through the geometry.
    const auto x = near_start(rp, 4, 0.01);
    const auto qb = rp.bishop_full_point(x);
    const auto xb = bp.reduced_point(qb);
    INFO(to_string(k));
    // Energy of the same geometry in the Bishop parametrisation (full vector: in stage I the first
    // angle is fixed in both problems, and only on the plane n0 . t^0 = 0 do the two fixed frames of
    // edge 0 coincide, so the reduced Bishop point is the same geometry only there).
    SystemState st;
    evaluate_state(bp.system(), qb, st);
    double Eb = 0;
    for (size_t r = 0; r < st.rods.size(); ++r) Eb += iss::energy(bp.system().rods[r], st.rods[r]).total();
    CHECK(rp.energy(x) == Approx(Eb).epsilon(1e-11));
    if (k != StageKind::Elastica) CHECK(rp.energy(x) == Approx(bp.energy(xb)).epsilon(1e-11));
    std::vector<double> cr(rp.num_constraints()), cb(rp.num_constraints());
    rp.constraints(x, cr);
    bp.constraints(xb, cb);
    for (size_t i = 0; i < cr.size(); ++i) CHECK(cr[i] == Approx(cb[i]).margin(1e-9));
  }
}

TEST_CASE("reference-frame stage: gradient, Jacobian and Hessian of the Lagrangian match finite differences",
          "[reference-stage]") {
  const CrossingPoint point = GENERATE(CrossingPoint::NearestVertex, CrossingPoint::Interpolated);
  INFO("crossing point " << to_string(point));
  CaseStudyStages S{point};
  for (const auto [k, f] : stage_forms()) {
    auto bp = S.make(k, f);
    ReferenceStageProblem p(bp);
    const int n = p.num_variables(), m = p.num_constraints();
    std::vector<double> x(n);
    p.start_point(x);
    std::mt19937 rng(6);
    std::uniform_real_distribution<double> U(-0.005, 0.005);
    for (auto& v : x) v += U(rng);
    std::vector<double> lambda(m);
    for (auto& l : lambda) l = 100 * U(rng);
    INFO(to_string(k) << " " << to_string(f));
    check_lagrangian_derivatives(p, x, 0.7, lambda, 1e-6);
  }
}
