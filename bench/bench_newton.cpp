// Where one newton iteration goes on stage III (docs/newton-profile.md): evaluation, Hessian,
// factorisation, solves, and the rest (line search bookkeeping, the stationarity measure's extra
// solves, the step's vector algebra), against one LDL^T factorisation of the same KKT matrix timed
// in the same run. Scenes: the case study's variants and generated plain weaves.
//   build/bench_newton --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// The counters are per iteration, in microseconds; `factorisation_us` is BM_Factorisation's.
#include <benchmark/benchmark.h>

#include <Eigen/SparseCholesky>

#include <any>
#include <memory>
#include <numeric>
#include <string>

#include "iss/generators.hpp"
#include "iss/kkt_system.hpp"
#include "iss/pipeline.hpp"
#include "iss/reference_stage_problem.hpp"
#include "iss/scene.hpp"
#include "iss/solvers/newton_solver.hpp"
#include "iss/solvers/registry.hpp"

namespace {

iss::Scene scene_named(const std::string& name) {
  if (name.rfind("plain-", 0) == 0) {  // plain-RxC-E: a generated plain weave with E edges a strand
    iss::WeaveOptions o;
    std::sscanf(name.c_str(), "plain-%dx%d-%d", &o.rows, &o.cols, &o.edges);
    return iss::generate_weave(iss::WeaveKind::Plain, o);
  }
  return iss::read_scene_file(std::string(ISS_SOURCE_DIR) + "/studies/scenes/" + name + ".json");
}

// Stage III of a scene as the pipeline hands it to newton: the whole overlap graph's strands (the
// scenes here are one connected weave), from newton's stage II shapes, in reference frames.
struct StageThree {
  iss::Scene scene;
  iss::StageProblem bishop;
  std::unique_ptr<iss::ReferenceStageProblem> problem;
};

std::unique_ptr<StageThree> stage_three(const std::string& name) {
  iss::Scene scene = scene_named(name);
  const auto* newton = iss::find_solver("newton");
  iss::PipelineOptions po;
  po.frame = iss::auto_frame(true, scene);
  po.last_stage = iss::StageKind::Twisted;
  const auto r = iss::run_pipeline(scene, "newton", newton->solve, po);
  const auto geometry_of = [&](const iss::StageResult& st) {
    std::vector<iss::StrandGeometry> g;
    for (const auto& s : st.strands) g.push_back({s.vertices, s.directors, s.rest_edge_length, s.stiffness});
    return iss::dofs_from_geometry(scene, g);
  };
  const auto q2 = geometry_of(r.stages[1]);  // also the clamps' source, as in the pipeline
  const auto overlaps = iss::select_overlaps(scene, q2);
  std::vector<int> all(scene.strands.size());
  std::iota(all.begin(), all.end(), 0);
  auto out = std::unique_ptr<StageThree>(new StageThree{
      scene, iss::make_stage(iss::StageKind::Interlaced, scene, all, q2, q2, overlaps), nullptr});
  out->problem = std::make_unique<iss::ReferenceStageProblem>(out->bishop);
  return out;
}

void BM_NewtonStageThree(benchmark::State& state, const std::string& name) {
  const auto s3 = stage_three(name);
  const auto* newton = iss::find_solver("newton");
  iss::SolverOptions so;
  so.max_iterations = 500;
  so.time_limit_s = 600;
  iss::NewtonDetails d;
  int iterations = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto rep = newton->solve(*s3->problem, so, {});
    iterations = rep.iterations;
    seconds = rep.wall_time_s;
    d = std::any_cast<iss::NewtonDetails>(rep.details);
    if (rep.exit != iss::SolverExit::Success) state.SkipWithError(("newton: " + rep.message.substr(0, 200)).c_str());
  }
  const double per = 1e6 / std::max(1, iterations);
  state.counters["iterations"] = iterations;
  state.counters["variables"] = s3->problem->num_variables();
  state.counters["constraints"] = s3->problem->num_constraints();
  state.counters["iteration_us"] = seconds * per;
  state.counters["setup_us"] = d.setup_s * per;
  state.counters["eval_fc_us"] = d.energy_and_constraints_s * per;
  state.counters["eval_gj_us"] = d.gradient_and_jacobian_s * per;
  state.counters["hessian_us"] = d.hessian_s * per;
  state.counters["factor_us"] = d.factorization_s * per;
  state.counters["factorisations_per_it"] = static_cast<double>(d.factorizations) / std::max(1, iterations);
  state.counters["solve_us"] = d.solve_s * per;
  state.counters["solves_per_it"] = static_cast<double>(d.solves) / std::max(1, iterations);
  state.counters["rest_us"] = (seconds - d.setup_s - d.energy_and_constraints_s - d.gradient_and_jacobian_s -
                               d.hessian_s - d.factorization_s - d.solve_s) * per;
}

// The KKT matrix of a problem at its start point (the Hessian of the energy there, the constraint
// block regularised as newton's is), its pattern ordered and analysed, assembled, not factorised;
// with the values it was assembled from, which KktSystem reads again in its solves.
struct StartKkt {
  std::vector<double> hessian, jacobian;
  std::unique_ptr<iss::KktSystem> kkt;
};

std::unique_ptr<StartKkt> kkt_at_start(iss::Problem& p,
                                       iss::KktFactorisation factorisation = iss::KktFactorisation::Automatic) {
  const int n = p.num_variables(), m = p.num_constraints();
  auto out = std::make_unique<StartKkt>();
  std::vector<double> x(n), lambda(m, 0.0);
  out->hessian.resize(p.hessian_structure().size());
  out->jacobian.resize(p.jacobian_structure().size());
  p.start_point(x);
  p.hessian_values(x, 1.0, lambda, out->hessian);
  p.jacobian_values(x, out->jacobian);
  out->kkt = std::make_unique<iss::KktSystem>(n, m, p.hessian_structure(), p.jacobian_structure(),
                                              iss::KktSystem::kDenseRowEntries, factorisation);
  double h_max = 0;
  for (double v : out->hessian) h_max = std::max(h_max, std::abs(v));
  out->kkt->assemble(out->hessian.data(), out->jacobian.data(), 1e-8 * h_max, 1e-4 / std::max(h_max, 1e-300));
  return out;
}

// One numeric LDL^T factorisation of the KKT matrix of stage III at its start point (kkt_at_start:
// the ordering and analysis outside the timing), as KktSystem chooses it (BM_Factorisation) and in
// each of its two forms; `supernodal` says which form ran, `nested_dissection` which order.
void factorisation(benchmark::State& state, const std::string& name, iss::KktFactorisation form) {
  const auto s3 = stage_three(name);
  const auto start = kkt_at_start(*s3->problem, form);
  iss::KktSystem& kkt = *start->kkt;
  int pos = 0, neg = 0;
  for (auto _ : state) benchmark::DoNotOptimize(kkt.factorize(pos, neg));
  state.counters["kkt_rows"] = s3->problem->num_variables() + s3->problem->num_constraints();
  state.counters["kkt_nonzeros"] = static_cast<double>(kkt.nonzeros());
  state.counters["supernodal"] = kkt.supernodal();
  state.counters["nested_dissection"] = kkt.nested_dissection();
}
void BM_Factorisation(benchmark::State& state, const std::string& name) {
  factorisation(state, name, iss::KktFactorisation::Automatic);
}
void BM_FactorisationSimplicial(benchmark::State& state, const std::string& name) {
  factorisation(state, name, iss::KktFactorisation::Simplicial);
}
void BM_FactorisationSupernodal(benchmark::State& state, const std::string& name) {
  factorisation(state, name, iss::KktFactorisation::Supernodal);
}
// The automatic choice on the benchmark argument's threads (KktSystem::set_threads).
void BM_FactorisationThreads(benchmark::State& state, const std::string& name) {
  const auto s3 = stage_three(name);
  const auto start = kkt_at_start(*s3->problem);
  iss::KktSystem& kkt = *start->kkt;
  kkt.set_threads(static_cast<int>(state.range(0)));
  int pos = 0, neg = 0;
  for (auto _ : state) benchmark::DoNotOptimize(kkt.factorize(pos, neg));
  state.counters["threads_used"] = kkt.factorisation_threads();
}

// Eigen's SimplicialLDLT (what KktSystem used before it kept its symbolic analysis) on the same
// permuted matrix as BM_Factorisation, in the same run; it also checks that KktSystem's pivots agree
// with Eigen's bit for bit (KktSystem performs the same operations in the same order).
void BM_FactorisationEigen(benchmark::State& state, const std::string& name) {
  const auto s3 = stage_three(name);
  const auto start = kkt_at_start(*s3->problem, iss::KktFactorisation::Simplicial);
  iss::KktSystem& kkt = *start->kkt;
  int pos = 0, neg = 0;
  kkt.factorize(pos, neg);
  using SpMat = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  Eigen::SimplicialLDLT<SpMat, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt;
  const SpMat& K = kkt.permuted_matrix();
  ldlt.analyzePattern(K);
  ldlt.factorize(K);
  const Eigen::VectorXd d = ldlt.vectorD();
  bool same = d.size() == static_cast<Eigen::Index>(kkt.pivots().size());
  for (Eigen::Index i = 0; same && i < d.size(); ++i) same = d[i] == kkt.pivots()[static_cast<size_t>(i)];
  if (!same) state.SkipWithError("KktSystem's pivots differ from Eigen's SimplicialLDLT");
  for (auto _ : state) ldlt.factorize(K);
  state.counters["same_pivots"] = same;
}

// The three stages of a scene, verdicts included (the pipeline as `iss solve` runs it), on the
// benchmark argument's threads.
void BM_ThreeStages(benchmark::State& state, const std::string& name) {
  const iss::Scene scene = scene_named(name);
  const auto* newton = iss::find_solver("newton");
  iss::PipelineOptions po;
  po.frame = iss::auto_frame(true, scene);
  po.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const auto r = iss::run_pipeline(scene, "newton", newton->solve, po);
    if (!r.all_converged()) state.SkipWithError("newton did not converge on every stage");
    for (size_t k = 0; k < r.stages.size(); ++k)
      state.counters[std::string("stage") + char('1' + k) + "_ms"] = 1e3 * r.stages[k].wall_time_s;
  }
}

}  // namespace

BENCHMARK_CAPTURE(BM_NewtonStageThree, case_study_v1, "case-study-v1")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Factorisation, case_study_v1, "case-study-v1")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, case_study_v1, "case-study-v1")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, case_study_v1, "case-study-v1")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationEigen, case_study_v1, "case-study-v1")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_NewtonStageThree, case_study_v2, "case-study-v2")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Factorisation, case_study_v2, "case-study-v2")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ThreeStages, case_study_v1, "case-study-v1")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_NewtonStageThree, plain_4x4, "plain-4x4-25")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Factorisation, plain_4x4, "plain-4x4-25")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, plain_4x4, "plain-4x4-25")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, plain_4x4, "plain-4x4-25")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationEigen, plain_4x4, "plain-4x4-25")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, plain_6x6, "plain-6x6-35")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, plain_6x6, "plain-6x6-35")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, plain_8x8, "plain-8x8-45")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, plain_8x8, "plain-8x8-45")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, triaxial_4, "weaves/triaxial-4")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, triaxial_4, "weaves/triaxial-4")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, triaxial_8, "weaves/triaxial-8")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, triaxial_8, "weaves/triaxial-8")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationThreads, triaxial_8, "weaves/triaxial-8")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_NewtonStageThree, plain_10x10, "plain-10x10-55")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Factorisation, plain_10x10, "plain-10x10-55")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, plain_10x10, "plain-10x10-55")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, plain_10x10, "plain-10x10-55")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationThreads, plain_10x10, "plain-10x10-55")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_FactorisationEigen, plain_10x10, "plain-10x10-55")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_NewtonStageThree, plain_20x20, "plain-20x20-100")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Factorisation, plain_20x20, "plain-20x20-100")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSimplicial, plain_20x20, "plain-20x20-100")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationSupernodal, plain_20x20, "plain-20x20-100")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_FactorisationThreads, plain_20x20, "plain-20x20-100")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ThreeStages, plain_20x20, "plain-20x20-100")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
