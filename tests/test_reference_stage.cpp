// The reference-frame stage problem is the same stage as the Bishop one, with an exact Hessian.
#include <catch2/catch.hpp>

#include "case_study.hpp"
#include "fd.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"

using namespace iss;
using namespace iss::test;

namespace {

std::vector<std::vector<double>> perturbed_starts(const Scene& sc, unsigned seed, double amp) {
  std::vector<std::vector<double>> q;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-amp, amp);
  for (const auto& s : sc.strands) {
    q.push_back(elastica_start(s, make_rod(s)));
    for (auto& v : q.back()) v += U(rng);
  }
  return q;
}

Scene with_crossing_point(Scene sc, CrossingPoint point) {
  for (auto& c : sc.crossings) c.point = point;
  return sc;
}

struct Stages {
  CrossingPoint point = CrossingPoint::NearestVertex;
  Scene sc = with_crossing_point(case_study_scene(), point);
  std::vector<std::vector<double>> q = perturbed_starts(sc, 9, 0.02);
  std::vector<SceneOverlap> ov = select_overlaps(sc, q);
  StageProblem make(StageKind k, OverlapForm f) const {
    return make_stage(k, sc, {0, 1, 2}, q, q, k == StageKind::Interlaced ? ov : std::vector<SceneOverlap>{}, f);
  }
};

}  // namespace

TEST_CASE("reference-frame stage: same energy and constraints as the Bishop stage at the same geometry",
          "[reference-stage]") {
  const CrossingPoint point = GENERATE(CrossingPoint::NearestVertex, CrossingPoint::Interpolated);
  INFO("crossing point " << to_string(point));
  Stages S{point};
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    auto bp = S.make(k, OverlapForm::Vector);
    ReferenceStageProblem rp(bp);
    REQUIRE(rp.num_variables() == bp.num_variables());
    REQUIRE(rp.num_constraints() == bp.num_constraints());
    std::vector<double> x(rp.num_variables());
    rp.start_point(x);
    // Move away from where the frames were taken, then compare through the geometry.
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> U(-0.01, 0.01);
    for (auto& v : x) v += U(rng);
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
  Stages S{point};
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    for (OverlapForm f : {OverlapForm::Vector, OverlapForm::Paper}) {
      if (k != StageKind::Interlaced && f == OverlapForm::Paper) continue;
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
      // Gradient.
      std::vector<double> g(n);
      p.gradient(x, g);
      CHECK(fd_relative_error([&](std::span<const double> y, std::span<double> o) { o[0] = p.energy(y); }, x, 1, g) <= 1e-6);
      // Jacobian.
      const auto& S = p.jacobian_structure();
      std::vector<double> vals(S.size()), J(static_cast<size_t>(m) * n, 0.0);
      p.jacobian_values(x, vals);
      for (size_t e = 0; e < S.size(); ++e) J[static_cast<size_t>(S[e].row) * n + S[e].col] += vals[e];
      CHECK(fd_relative_error([&](std::span<const double> y, std::span<double> c) { p.constraints(y, c); }, x, m, J) <= 1e-6);
      // Hessian of the Lagrangian against differences of its gradient g + J^T lambda.
      const auto& H = p.hessian_structure();
      std::vector<double> hv(H.size()), Hd(static_cast<size_t>(n) * n, 0.0);
      p.hessian_values(x, 0.7, lambda, hv);
      for (size_t e = 0; e < H.size(); ++e) {
        REQUIRE(H[e].row >= H[e].col);
        Hd[static_cast<size_t>(H[e].row) * n + H[e].col] += hv[e];
        if (H[e].row != H[e].col) Hd[static_cast<size_t>(H[e].col) * n + H[e].row] += hv[e];
      }
      auto lag_grad = [&](std::span<const double> y, std::span<double> out) {
        std::vector<double> gg(n), jv(S.size());
        p.gradient(y, gg);
        p.jacobian_values(y, jv);
        for (int i = 0; i < n; ++i) out[i] = 0.7 * gg[i];
        for (size_t e = 0; e < S.size(); ++e) out[S[e].col] += lambda[S[e].row] * jv[e];
      };
      CHECK(fd_relative_error(lag_grad, x, n, Hd) <= 1e-6);
    }
  }
}
