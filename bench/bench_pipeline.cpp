// Whole-scene form finding (stages I, II, III of the case study's variant 1) per exact-Hessian
// back-end, verdicts included. Compare the back-ends by the ratio of their times in one run:
//   build/bench_pipeline --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// A back-end that does not converge on every stage is reported as an error, not as a time.
#include <benchmark/benchmark.h>

#include <string>

#include "iss/pipeline.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/scene.hpp"

namespace {

void BM_CaseStudyScene(benchmark::State& state, const std::string& solver, const std::string& scene_file) {
  const iss::Scene scene = iss::read_scene_file(std::string(ISS_SOURCE_DIR) + "/" + scene_file);
  const iss::SolverInfo* info = iss::find_solver(solver);
  if (!info) {
    state.SkipWithError(("unknown back-end " + solver).c_str());
    return;
  }
  iss::PipelineOptions po;
  po.frame = info->needs_hessian ? iss::Frame::Reference : iss::Frame::Bishop;
  int iterations = 0;
  for (auto _ : state) {
    const auto r = iss::run_pipeline(scene, info->name, info->solve, po);
    if (!r.all_converged()) {
      state.SkipWithError((solver + " did not converge on every stage").c_str());
      break;
    }
    iterations = 0;
    for (const auto& st : r.stages) iterations += st.iterations;
    benchmark::DoNotOptimize(r.stages.back().energy.total());
  }
  state.counters["solver_iterations"] = iterations;
}

BENCHMARK_CAPTURE(BM_CaseStudyScene, newton_v1, "newton", "studies/scenes/case-study-v1.json")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CaseStudyScene, ipopt_exact_v1, "ipopt-exact", "studies/scenes/case-study-v1.json")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CaseStudyScene, newton_v2, "newton", "studies/scenes/case-study-v2.json")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_CaseStudyScene, ipopt_exact_v2, "ipopt-exact", "studies/scenes/case-study-v2.json")
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
