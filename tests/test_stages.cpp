// Stage problems: the deterministic start, reduced Jacobians, least-squares energy, the verdict.
#include <catch2/catch.hpp>

#include "case_study.hpp"
#include "fd.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"

using namespace iss;
using namespace iss::test;

namespace {

double violation_at(StageProblem& p, std::span<const double> x) {
  std::vector<double> c(p.num_constraints()), cl(c.size()), cu(c.size());
  p.constraints(x, c);
  p.constraint_bounds(cl, cu);
  return max_violation(c, cl, cu);
}

std::vector<std::vector<double>> starts(const Scene& sc) {
  std::vector<std::vector<double>> q;
  for (const auto& s : sc.strands) q.push_back(elastica_start(s, make_rod(s)));
  return q;
}

// A start for stage II/III tests: the stage I start with some bending and twist added.
std::vector<std::vector<double>> perturbed(const Scene& sc, unsigned seed) {
  auto q = starts(sc);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-0.02, 0.02);
  for (auto& v : q)
    for (auto& e : v) e += U(rng);
  return q;
}

double reduced_jacobian_error(StageProblem& p, std::vector<double> x) {
  const int n = p.num_variables(), m = p.num_constraints();
  const auto& S = p.jacobian_structure();
  std::vector<double> vals(S.size()), J(static_cast<size_t>(m) * n, 0.0);
  p.jacobian_values(x, vals);
  for (size_t k = 0; k < S.size(); ++k) J[static_cast<size_t>(S[k].row) * n + S[k].col] += vals[k];
  auto f = [&](std::span<const double> y, std::span<double> c) { p.constraints(y, c); };
  return fd_relative_error(f, x, m, J);
}

}  // namespace

TEST_CASE("stage I start is the flat strand bent into a feasible upward arch", "[stages]") {
  const Scene sc = case_study_scene();
  for (int s = 0; s < 3; ++s) {
    auto p = make_stage(StageKind::Elastica, sc, {s}, starts(sc), {starts(sc)[s]});
    std::vector<double> x(p.num_variables());
    p.start_point(x);
    CHECK(violation_at(p, x) <= 1e-12);
    const auto q = p.full_point(x);
    const int mid = 3 * (sc.strands[s].edges / 2);
    CHECK(q[mid + 2] > 0.5);  // crown above the supports
  }
}

TEST_CASE("stage problems' reduced Jacobians match finite differences in every stage", "[stages]") {
  const Scene sc = case_study_scene();
  const auto q = perturbed(sc, 3);
  auto ov = select_overlaps(sc, q);
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    for (OverlapForm f : {OverlapForm::Vector, OverlapForm::Paper}) {
      auto p = make_stage(k, sc, {0, 1, 2}, q, q, k == StageKind::Interlaced ? ov : std::vector<SceneOverlap>{}, f);
      std::vector<double> x(p.num_variables());
      p.start_point(x);
      INFO(to_string(k) << " " << to_string(f));
      CHECK(reduced_jacobian_error(p, x) <= 1e-6);
      // and the reduced gradient
      std::vector<double> g(x.size());
      p.gradient(x, g);
      auto fe = [&](std::span<const double> y, std::span<double> out) { out[0] = p.energy(y); };
      CHECK(fd_relative_error(fe, x, 1, g) <= 1e-6);
    }
  }
}

TEST_CASE("fixed degrees of freedom are eliminated from the variables", "[stages]") {
  const Scene sc = case_study_scene();
  const auto q = starts(sc);
  const int n = 21;
  auto p1 = make_stage(StageKind::Elastica, sc, {0}, q, {q[0]});
  // 3 (n + 1) + n DOFs less x_0, x_n and theta^0; n lengths, 2 planes, 1 end frame.
  CHECK(p1.num_variables() == 3 * (n + 1) + n - 7);
  CHECK(p1.num_constraints() == n + 3);
  auto p2 = make_stage(StageKind::Twisted, sc, {0}, q, {q[0]});
  CHECK(p2.num_variables() == 3 * (n + 1) + n - 13);
  CHECK(p2.num_constraints() == n - 2 + 1);
}

TEST_CASE("least-squares form of the energy: half the squared residuals is the energy", "[stages]") {
  const Scene sc = case_study_scene();
  const auto q = perturbed(sc, 5);
  auto p = make_stage(StageKind::Twisted, sc, {0, 1}, q, {q[0], q[1]});
  std::vector<double> x(p.num_variables());
  p.start_point(x);
  std::vector<double> r(p.num_energy_residuals());
  p.energy_residuals(x, r);
  double half = 0;
  for (double v : r) half += 0.5 * v * v;
  CHECK(half == Approx(p.energy(x)).epsilon(1e-12));
  const auto& S = p.energy_residual_jacobian_structure();
  std::vector<double> vals(S.size()), J(r.size() * x.size(), 0.0);
  p.energy_residual_jacobian_values(x, vals);
  for (size_t k = 0; k < S.size(); ++k) J[S[k].row * x.size() + S[k].col] += vals[k];
  auto f = [&](std::span<const double> y, std::span<double> out) { p.energy_residuals(y, out); };
  CHECK(fd_relative_error(f, x, static_cast<int>(r.size()), J) <= 1e-6);
}

TEST_CASE("verdict: the exact planar elastica passes, a perturbed copy fails", "[stages][verdict]") {
  const Scene sc = case_study_scene();
  const auto& s = sc.strands[0];
  const auto k = rectangular_section(s.material);
  const auto ref = planar_elastica(s.edges, k.B2, s.length, s.span());
  REQUIRE(ref.residual < 1e-11);
  const BishopRod rod = make_rod(s);
  auto q = planar_elastica_dofs(s, rod.num_dofs(), ref.angles);
  // The verdict at a full vector: the stage rebuilt there, its stationarity measured in the reference
  // frames taken at that point, as assess_stage does.
  const auto verdict_at = [&](const std::vector<double>& qa) {
    auto p = make_stage(StageKind::Elastica, sc, {0}, {q}, {qa});
    ReferenceStageProblem measured(p);
    std::vector<double> x(p.num_variables()), xm(measured.num_variables());
    p.start_point(x);
    measured.start_point(xm);
    return assess_point(p, x, {}, &measured, xm);
  };
  auto p = make_stage(StageKind::Elastica, sc, {0}, {q}, {q});
  std::vector<double> x(p.num_variables());
  p.start_point(x);
  const auto v = verdict_at(q);
  CHECK(v.converged());
  CHECK(v.max_violation <= 1e-12);
  CHECK(v.kkt_residual <= 1e-10);
  CHECK(v.stationarity.minimum);
  CHECK(p.energy(x) == Approx(ref.energy).epsilon(1e-12));
  // Perturb one interior vertex by 1 micrometre along the chord: infeasible and not stationary.
  auto qp = q;
  qp[3 * 5] += 1e-6;
  const auto vp = verdict_at(qp);
  CHECK_FALSE(vp.converged());
  CHECK_FALSE(vp.feasible);
  // Rotate the panel about the strand by a small angle: feasible, but no longer an equilibrium.
  auto qt = q;
  qt[rod.theta_dof(s.edges / 2)] += 1e-3;
  const auto vt = verdict_at(qt);
  CHECK(vt.feasible);
  CHECK_FALSE(vt.stationary);
  CHECK(stage_status(SolverExit::Success, vt) == StageStatus::Failed);
  CHECK(stage_status(SolverExit::IterationLimit, vt) == StageStatus::MaxIterations);
}

// The verdict solves its least squares block by block (one per connected group of constraint rows);
// the residual must be that of one rank-revealing factorisation of the whole Jacobian, entry by
// entry, and the sparse QR of large blocks must give the dense one's.
TEST_CASE("verdict: block-wise least squares equals the whole-matrix one", "[stages][verdict]") {
  const Scene sc = case_study_scene();
  const auto q = perturbed(sc, 7);
  const auto ov = select_overlaps(sc, q);
  for (StageKind k : {StageKind::Elastica, StageKind::Twisted, StageKind::Interlaced}) {
    for (OverlapForm f : {OverlapForm::Vector, OverlapForm::Paper}) {
      if (k != StageKind::Interlaced && f == OverlapForm::Paper) continue;
      auto p = make_stage(k, sc, {0, 1, 2}, q, q, k == StageKind::Interlaced ? ov : std::vector<SceneOverlap>{}, f);
      const int n = p.num_variables(), m = p.num_constraints();
      std::vector<double> x(n);
      p.start_point(x);
      // Moved off the start point, so that the residual is far from rounding in every strand.
      for (int i = 0; i < n; ++i) x[i] += 1e-3 * std::sin(1.0 + i);
      std::vector<double> cl(m), cu(m);
      p.constraint_bounds(cl, cu);
      REQUIRE(cl == cu);  // the reference below takes every row as an equality
      const auto& S = p.jacobian_structure();
      std::vector<double> g(n), vals(S.size());
      p.gradient(x, g);
      p.jacobian_values(x, vals);
      Eigen::MatrixXd At = Eigen::MatrixXd::Zero(n, m);
      for (size_t e = 0; e < vals.size(); ++e) At(S[e].col, S[e].row) += vals[e];
      const Eigen::Map<const Eigen::VectorXd> gv(g.data(), n);
      const Eigen::VectorXd ref = gv + At * Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(At).solve(-gv);
      const double scale = std::max(1.0, gv.lpNorm<Eigen::Infinity>());
      INFO(to_string(k) << " " << to_string(f) << ": |r| " << ref.lpNorm<Eigen::Infinity>() << ", |g| " << scale);
      REQUIRE(ref.lpNorm<Eigen::Infinity>() > 1e-6 * scale);
      const std::vector<bool> equality(m, true);
      for (long limit : {kDenseLeastSquaresLimit, 0L}) {  // 0: every block through SuiteSparseQR
        INFO("dense limit " << limit);
        const auto r = stationarity_residual(n, S, vals, g, equality, limit);
        REQUIRE(static_cast<int>(r.size()) == n);
        double diff = 0;
        for (int i = 0; i < n; ++i) diff = std::max(diff, std::abs(r[i] - ref[i]));
        CHECK(diff <= 1e-13 * scale);
      }
      CHECK(assess_point(p, x).kkt_residual == Approx(ref.lpNorm<Eigen::Infinity>() / scale).epsilon(1e-9));
    }
  }
}

TEST_CASE("discrete elastica energy converges to the continuum at second order", "[stages][exact]") {
  // The independent planar reference at 20 ... 160 edges against GSL's elliptic-integral value.
  const Scene sc = case_study_scene();
  for (const auto& s : sc.strands) {
    const double B2 = rectangular_section(s.material).B2;
    const double Ec = continuum_elastica_energy(B2, s.length, s.span());
    double prev = 0;
    for (int n : {20, 40, 80, 160}) {
      const double err = planar_elastica(n, B2, s.length, s.span()).energy - Ec;
      CHECK(err > 0);
      if (prev != 0) CHECK(prev / err == Approx(4.0).margin(0.3));
      prev = err;
    }
  }
}

TEST_CASE("continuum elastica energies match the case study's known values", "[exact]") {
  CHECK(continuum_elastica_energy(21.6, 6.0, 3.9) == Approx(13.6928972).epsilon(1e-8));
  CHECK(continuum_elastica_energy(21.6, 5.5, 4.0) == Approx(11.3756582).epsilon(1e-8));
  CHECK(continuum_elastica_energy(21.6, 7.5, 5.1) == Approx(9.92524031).epsilon(1e-8));
}

namespace {

// Every value of E has a word of its own that reads back to it; a word that is none is refused
// with a message naming the kind of word and listing the accepted ones.
template <WordEnum E>
void check_words(const std::string& what) {
  std::vector<std::string> seen;
  for (const auto& [value, word] : EnumWords<E>::words) {
    INFO(what << " " << word);
    CHECK(std::string(to_string(value)) == word);
    CHECK(parse_word<E>(word) == value);
    CHECK(std::find(seen.begin(), seen.end(), word) == seen.end());
    seen.push_back(word);
  }
  CHECK_FALSE(from_string<E>("sideways").has_value());
  CHECK_THROWS_WITH(parse_word<E>("sideways"), Catch::StartsWith("unknown " + what + " 'sideways' (expected \"" +
                                                                 std::string(EnumWords<E>::words[0].second) + "\""));
}

}  // namespace

TEST_CASE("enum words: one word per value, read back to it; an unknown word is refused with the accepted ones",
          "[stages][words]") {
  check_words<StageKind>("stage");
  check_words<OverlapForm>("overlap form");
  check_words<Frame>("frame");
  check_words<SolverExit>("solver exit");
  check_words<StageStatus>("stage status");
  check_words<TorsionModel>("torsion model");
  // The words of the result format (docs/studies.md), spelled out once here against a silent rename.
  CHECK(expected_words<StageStatus>() ==
        "\"converged\", \"max_iterations\", \"time_limit\", \"infeasible\", \"diverged\" or \"failed\"");
  CHECK(expected_words<StageKind>() == "\"elastica\", \"twisted\" or \"interlaced\"");
  CHECK(expected_words<SolverExit>() ==
        "\"success\", \"max_iterations\", \"time_limit\", \"infeasible\", \"diverged\", \"failed\" or \"refused\"");
}
