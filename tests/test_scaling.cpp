// Unit-free numbers: ScaledProblem's derivatives against finite differences of its own energy and
// constraints, the stage problems' suggested scales, and newton's iterates in metres and millimetres.
#include <catch2/catch.hpp>

#include "backends.hpp"
#include "case_study.hpp"
#include "fd.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/solvers/registry.hpp"
#include "source_tree.hpp"

using namespace iss;
using namespace iss::test;

namespace {

std::vector<double> dense_jacobian(const std::vector<SparsityEntry>& s, const std::vector<double>& v, int rows, int n) {
  std::vector<double> J(static_cast<size_t>(rows) * n, 0.0);
  for (size_t e = 0; e < s.size(); ++e) J[static_cast<size_t>(s[e].row) * n + s[e].col] += v[e];
  return J;
}

// The case study's stage III in the reference frame, from a stage II-like start.
struct Interlaced {
  Scene sc = case_study_scene();
  std::vector<std::vector<double>> q;
  std::vector<SceneOverlap> ov;
  std::unique_ptr<StageProblem> bishop;
  Interlaced() {
    for (const auto& s : sc.strands) q.push_back(elastica_start(s, make_rod(s)));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> U(-0.02, 0.02);
    for (auto& qs : q)
      for (auto& v : qs) v += U(rng);
    ov = select_overlaps(sc, q);
    bishop = std::make_unique<StageProblem>(make_stage(StageKind::Interlaced, sc, {0, 1, 2}, q, q, ov, OverlapForm::Vector));
  }
};

}  // namespace

TEST_CASE("stage problems suggest unit-free scales: positions and lengths by the strand length, energy by B/L",
          "[scaling]") {
  Interlaced S;
  double so = 0;
  std::vector<double> sx, sc;
  REQUIRE(ScaledProblem::suggested(*S.bishop, so, sx, sc));
  double L = 0, B = 0;
  for (const auto& s : S.sc.strands) {
    L += s.length / 3.0;
    const auto st = rectangular_section(s.material);
    B = std::max({B, st.B1, st.B2, st.beta});
  }
  CHECK(so == Approx(L / B).epsilon(1e-14));
  // Positions (and only they) are scaled: mark every angle DOF of the system and reduce.
  const RodSystem& sys = S.bishop->system();
  std::vector<double> is_angle(sys.num_dofs, 0.0);
  for (size_t r = 0; r < sys.rods.size(); ++r)
    for (int j = 0; j < sys.rods[r].edges(); ++j) is_angle[sys.offset[r] + sys.rods[r].theta_dof(j)] = 1.0;
  const auto angle_var = S.bishop->reduced_point(is_angle);
  REQUIRE(angle_var.size() == sx.size());
  for (size_t i = 0; i < sx.size(); ++i) {
    INFO("variable " << i);
    if (angle_var[i] == 1.0) CHECK(sx[i] == 1.0);
    else CHECK(sx[i] == Approx(1.0 / L).epsilon(1e-14));
  }
  // Length rows (edge lengths, overlap offsets) by 1/L, angle rows (end alignment) as they are.
  const auto& cs = S.bishop->constraint_set();
  int angle_rows = 0;
  for (int k = 0; k < cs.rows(); ++k) {
    const bool metre = cs.blocks()[cs.row_block()[k]]->unit() == ConstraintUnit::Metre;
    angle_rows += !metre;
    CHECK(sc[k] == (metre ? Approx(1.0 / L).epsilon(1e-14) : Approx(1.0)));
  }
  CHECK(angle_rows > 0);
  ReferenceStageProblem rp(*S.bishop);
  double so2 = 0;
  std::vector<double> sx2, sc2;
  REQUIRE(ScaledProblem::suggested(rp, so2, sx2, sc2));
  CHECK(so2 == so);
  CHECK(sx2 == sx);
  CHECK(sc2 == sc);
}

TEST_CASE("ScaledProblem: gradient, Jacobian and Hessian of the Lagrangian against finite differences",
          "[scaling]") {
  Interlaced S;
  ReferenceStageProblem rp(*S.bishop);
  double so = 0;
  std::vector<double> sx, sc;
  REQUIRE(ScaledProblem::suggested(rp, so, sx, sc));
  ScaledProblem p(rp, so, sx, sc);
  const int n = p.num_variables(), m = p.num_constraints();
  std::vector<double> x(n), x_inner(n);
  p.start_point(x);
  rp.start_point(x_inner);
  std::vector<double> back = x;
  p.unscale(back);
  for (int i = 0; i < n; ++i) CHECK(back[i] == Approx(x_inner[i]).epsilon(1e-15).margin(1e-300));
  CHECK(p.energy(x) == Approx(so * rp.energy(x_inner)).epsilon(1e-14));

  std::vector<double> g(n);
  p.gradient(x, g);
  const double eg = fd_relative_error([&](std::span<const double> y, std::span<double> f) { f[0] = p.energy(y); }, x, 1, g);
  CHECK(eg < 1e-6);

  std::vector<double> jv(p.jacobian_structure().size());
  p.jacobian_values(x, jv);
  const auto J = dense_jacobian(p.jacobian_structure(), jv, m, n);
  const double ej = fd_relative_error([&](std::span<const double> y, std::span<double> c) { p.constraints(y, c); }, x, m, J);
  CHECK(ej < 1e-6);

  // Hessian of  w f~ + l~ . c~  against differences of its gradient  w g~ + J~^T l~.
  std::vector<double> lam(m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  for (auto& l : lam) l = U(rng);
  const double w = 0.7;
  std::vector<double> hv(p.hessian_structure().size());
  p.hessian_values(x, w, lam, hv);
  std::vector<double> H = dense_jacobian(p.hessian_structure(), hv, n, n);
  for (const auto& e : p.hessian_structure())
    if (e.row != e.col) H[static_cast<size_t>(e.col) * n + e.row] = H[static_cast<size_t>(e.row) * n + e.col];
  auto grad_lagrangian = [&](std::span<const double> y, std::span<double> out) {
    std::vector<double> gy(n), jy(p.jacobian_structure().size());
    p.gradient(y, gy);
    p.jacobian_values(y, jy);
    for (int i = 0; i < n; ++i) out[i] = w * gy[i];
    const auto& js = p.jacobian_structure();
    for (size_t e = 0; e < js.size(); ++e) out[js[e].col] += lam[js[e].row] * jy[e];
  };
  CHECK(fd_relative_error(grad_lagrangian, x, n, H) < 1e-6);
}

TEST_CASE("ScaledProblem refuses non-positive or missized scales", "[scaling]") {
  Interlaced S;
  const int n = S.bishop->num_variables(), m = S.bishop->num_constraints();
  CHECK_THROWS_AS(ScaledProblem(*S.bishop, 0.0, std::vector<double>(n, 1.0), std::vector<double>(m, 1.0)), std::invalid_argument);
  CHECK_THROWS_AS(ScaledProblem(*S.bishop, 1.0, std::vector<double>(n - 1, 1.0), std::vector<double>(m, 1.0)), std::invalid_argument);
  std::vector<double> bad(m, 1.0);
  bad[0] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(ScaledProblem(*S.bishop, 1.0, std::vector<double>(n, 1.0), bad), std::invalid_argument);
}

// The stress study's unit pair: the case study in metres and in millimetres (E rescaled). Newton's
// iterates are the same numbers; only where the caller's-unit stopping tests meet the rounding floor
// may the two stop an iteration apart (and later stages then start a rounding error apart).
TEST_CASE("newton takes the same iterates on the case study in metres and in millimetres", "[scaling][units]") {
  const Scene m = read_scene_file(stress_scene_path("units-m"));
  const Scene mm = read_scene_file(stress_scene_path("units-mm"));
  const auto* newton = find_solver("newton");
  SECTION("stage I of every strand, from the same flat start: the same path") {
    for (size_t s = 0; s < m.strands.size(); ++s) {
      std::vector<std::vector<double>> qm{elastica_start(m.strands[s], make_rod(m.strands[s]))};
      std::vector<std::vector<double>> qmm{elastica_start(mm.strands[s], make_rod(mm.strands[s]))};
      StageProblem bm = make_stage(StageKind::Elastica, m, {static_cast<int>(s)}, qm, qm, {}, OverlapForm::Vector);
      StageProblem bmm = make_stage(StageKind::Elastica, mm, {static_cast<int>(s)}, qmm, qmm, {}, OverlapForm::Vector);
      ReferenceStageProblem rm(bm), rmm(bmm);
      SolverOptions o;
      const auto a = newton->solve(rm, o, nullptr);
      const auto b = newton->solve(rmm, o, nullptr);
      INFO("strand " << s << ": " << a.iterations << " against " << b.iterations << " iterations");
      CHECK(std::abs(a.iterations - b.iterations) <= 1);
      const size_t common = std::min(a.history.size(), b.history.size());
      REQUIRE(common >= 3);
      // "The same" up to rounding that the KKT solves amplify: the unit change rounds the data
      // differently, and after two steps the energies differ by up to 1.5e-9 (measured). A different
      // path, which is what unscaled newton takes here, differs by 1e-3 and more.
      for (size_t i = 0; i < common; ++i) {
        CHECK(b.history[i].energy == Approx(1e3 * a.history[i].energy).epsilon(1e-6));
        CHECK(b.history[i].max_violation == Approx(1e3 * a.history[i].max_violation).epsilon(1e-4).margin(1e-9));
      }
    }
  }
  SECTION("every stage: the same equilibria, iteration counts at most one apart per subproblem") {
    PipelineOptions po;
    po.frame = Frame::Reference;
    const auto rm = run_pipeline(m, "newton", newton->solve, po);
    const auto rmm = run_pipeline(mm, "newton", newton->solve, po);
    REQUIRE(rm.stages.size() == 3);
    REQUIRE(rmm.stages.size() == 3);
    for (size_t k = 0; k < 3; ++k) {
      const auto& a = rm.stages[k];
      const auto& b = rmm.stages[k];
      INFO(to_string(a.kind) << ": " << a.iterations << " against " << b.iterations << " iterations");
      CHECK(a.status == StageStatus::Converged);
      CHECK(b.status == StageStatus::Converged);
      CHECK(b.energy.total() == Approx(1e3 * a.energy.total()).epsilon(1e-9));
      CHECK(std::abs(a.iterations - b.iterations) <= a.subproblems);
    }
  }
}

TEST_CASE("ipopt-exact, given the same scales, takes as many iterations in metres as in millimetres", "[scaling][units]" ISS_NEEDS_IPOPT) {
  const Scene m = read_scene_file(stress_scene_path("units-m"));
  const Scene mm = read_scene_file(stress_scene_path("units-mm"));
  PipelineOptions po;
  po.frame = Frame::Reference;
  const auto* ipopt = find_solver("ipopt-exact");
  const auto rm = run_pipeline(m, "ipopt-exact", ipopt->solve, po);
  const auto rmm = run_pipeline(mm, "ipopt-exact", ipopt->solve, po);
  REQUIRE(rm.stages.size() == 3);
  REQUIRE(rmm.stages.size() == 3);
  for (size_t k = 0; k < 3; ++k) {
    INFO(to_string(rm.stages[k].kind) << ": " << rm.stages[k].iterations << " against " << rmm.stages[k].iterations);
    CHECK(rm.stages[k].status == StageStatus::Converged);
    CHECK(rmm.stages[k].status == StageStatus::Converged);
    CHECK(rmm.stages[k].energy.total() == Approx(1e3 * rm.stages[k].energy.total()).epsilon(1e-9));
    CHECK(std::abs(rm.stages[k].iterations - rmm.stages[k].iterations) <= rm.stages[k].subproblems);
  }
}
