// Exact-Hessian cost of the reference-frame (time-parallel) parametrisation: one strand's energy,
// gradient and Hessian (energy_gradient_hessian) against its energy and gradient alone, 21 ... 21 000
// edges, and the whole Lagrangian Hessian of the case study's interlaced stage
// (ReferenceStageProblem::hessian_values), the Newton solver's hot spot; also that stage's set-up,
// gradient + Jacobian, and the verdict (assess_point) on its Bishop form.
// Counter "per_stencil": time per interior-vertex stencil (11 DOFs).
//   build/bench_reference --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <string>

#include "iss/pipeline.hpp"
#include "iss/reference_rod.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/scene.hpp"
#include "iss/stages.hpp"
#include "iss/verdict.hpp"

namespace {

// A case-study-like strand (6 long, case-study stiffness) bent out of plane and twisted, with
// reference frames taken at a nearby point so that the reference twist is non-zero everywhere.
struct Strand {
  iss::ReferenceRod rod;
  std::vector<double> q;
};

Strand make_strand(int n) {
  iss::RodParameters p{n, 6.0 / n, {13500.0, 21.6, 33.23}, iss::Vec3::UnitX(), iss::Vec3::UnitY()};
  auto bishop_q = [&](double wobble) {
    iss::BishopRod rod(p);
    std::vector<double> q(rod.num_dofs());
    for (int i = 0; i <= n; ++i) {
      const double s = 6.0 * i / n;
      q[3 * i] = 2.0 * std::sin(0.5 * s);
      q[3 * i + 1] = 0.3 * std::sin(2.0 * s) + wobble * std::cos(7.0 * s);
      q[3 * i + 2] = 1.5 * std::sin(s * 0.5) * std::cos(0.3 * s);
    }
    for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = 0.8 * j / n;
    iss::RodState st;
    iss::evaluate_state(rod, q, st);
    return std::make_pair(rod, st);
  };
  const auto [rod_ref, st_ref] = bishop_q(0.02);  // frames near, not at, the evaluation point
  const auto [rod_eval, st_eval] = bishop_q(0.0);
  iss::ReferenceRod rod(p, iss::reference_frames_from_bishop(st_ref));
  const iss::StrandGeometry g = iss::strand_geometry(rod_eval, st_eval);
  return {rod, iss::dofs_from_geometry(rod, g.vertices, g.directors)};
}

void per_stencil(benchmark::State& state, int stencils) {
  state.counters["per_stencil"] = benchmark::Counter(static_cast<double>(state.iterations()) * stencils,
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_EnergyGradientHessian(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Strand s = make_strand(n);
  std::vector<double> g(s.rod.num_dofs()), h(s.rod.hessian_structure().size());
  for (auto _ : state) {
    auto E = iss::energy_gradient_hessian(s.rod, s.q, g, h);
    benchmark::DoNotOptimize(E);
    benchmark::DoNotOptimize(h.data());
  }
  per_stencil(state, n - 1);
}
BENCHMARK(BM_EnergyGradientHessian)->Arg(21)->Arg(210)->Arg(2100)->Arg(21000)->Unit(benchmark::kMicrosecond);

// The same without the Hessian: what a first-order back-end pays per iterate.
void BM_EnergyGradient(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Strand s = make_strand(n);
  std::vector<double> g(s.rod.num_dofs());
  for (auto _ : state) {
    auto E = iss::energy_and_gradient(s.rod, s.q, g);
    benchmark::DoNotOptimize(E);
    benchmark::DoNotOptimize(g.data());
  }
  per_stencil(state, n - 1);
}
BENCHMARK(BM_EnergyGradient)->Arg(21)->Arg(210)->Arg(2100)->Arg(21000)->Unit(benchmark::kMicrosecond);

// A stage of the case study (3 strands of `edges` edges; interlaced by default, with vector overlaps)
// from its twisted start.
iss::StageProblem case_study_stage(int edges, iss::StageKind kind = iss::StageKind::Interlaced) {
  iss::Scene sc = iss::read_scene_file(std::string(ISS_SOURCE_DIR) + "/studies/scenes/case-study-v2.json");
  for (auto& st : sc.strands) st.edges = edges;
  std::vector<std::vector<double>> q;
  std::vector<int> all;
  for (size_t k = 0; k < sc.strands.size(); ++k) {
    const auto rod = iss::make_rod(sc.strands[k]);
    q.push_back(iss::twisted_start(sc.strands[k], rod, iss::elastica_start(sc.strands[k], rod)));
    all.push_back(static_cast<int>(k));
  }
  const auto ov = kind == iss::StageKind::Interlaced ? iss::select_overlaps(sc, q) : std::vector<iss::SceneOverlap>{};
  return iss::make_stage(kind, sc, all, q, q, ov);
}

// The stage's start point perturbed a little, so that nothing sits exactly at the frames' point.
std::vector<double> perturbed_start(const iss::Problem& p, std::mt19937& rng) {
  std::vector<double> x(p.num_variables());
  p.start_point(x);
  std::uniform_real_distribution<double> U(-0.01, 0.01);
  for (auto& xi : x) xi += U(rng);
  return x;
}

// Set-up cost of the reference-frame stage, paid once per subproblem.
void BM_StageConstruct(benchmark::State& state) {
  const iss::StageProblem bp = case_study_stage(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    iss::ReferenceStageProblem p(bp);
    benchmark::DoNotOptimize(p.hessian_structure().data());
  }
}
BENCHMARK(BM_StageConstruct)->Arg(21)->Arg(210)->Unit(benchmark::kMicrosecond);

// One gradient and one Jacobian of the stage: what a back-end asks for at every iterate.
void BM_StageGradientJacobian(benchmark::State& state) {
  const iss::StageProblem bp = case_study_stage(static_cast<int>(state.range(0)));
  iss::ReferenceStageProblem p(bp);
  std::mt19937 rng(3);
  const auto x = perturbed_start(p, rng);
  std::vector<double> g(p.num_variables()), v(p.jacobian_structure().size());
  for (auto _ : state) {
    p.gradient(x, g);
    p.jacobian_values(x, v);
    benchmark::DoNotOptimize(g.data());
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_StageGradientJacobian)->Arg(21)->Arg(210)->Unit(benchmark::kMicrosecond);

// The workbench's verdict on the (Bishop) stage, as assess_stage computes it once per stage.
void BM_AssessPoint(benchmark::State& state, iss::StageKind kind) {
  iss::StageProblem bp = case_study_stage(static_cast<int>(state.range(0)), kind);
  std::mt19937 rng(3);
  const auto x = perturbed_start(bp, rng);
  for (auto _ : state) {
    const auto v = iss::assess_point(bp, x);
    benchmark::DoNotOptimize(v.kkt_residual);
  }
}
BENCHMARK_CAPTURE(BM_AssessPoint, interlaced, iss::StageKind::Interlaced)->Arg(21)->Arg(210)->Unit(benchmark::kMicrosecond);
// Stage II of all three strands, as the pipeline assesses it: no row couples two strands, so the
// least squares splits into one block per strand.
BENCHMARK_CAPTURE(BM_AssessPoint, twisted, iss::StageKind::Twisted)->Arg(21)->Arg(210)->Unit(benchmark::kMicrosecond);

void BM_StageHessianValues(benchmark::State& state) {
  const iss::StageProblem bp = case_study_stage(static_cast<int>(state.range(0)));
  iss::ReferenceStageProblem p(bp);
  std::mt19937 rng(3);
  const auto x = perturbed_start(p, rng);
  std::vector<double> lambda(p.num_constraints()), v(p.hessian_structure().size());
  std::uniform_real_distribution<double> U(-0.01, 0.01);
  for (auto& l : lambda) l = 100 * U(rng);
  for (auto _ : state) {
    p.hessian_values(x, 0.7, lambda, v);
    benchmark::DoNotOptimize(v.data());
  }
  int stencils = 0;
  for (const auto& r : p.rods()) stencils += r.edges() - 1;
  per_stencil(state, stencils);
}
BENCHMARK(BM_StageHessianValues)->Arg(21)->Arg(210)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
