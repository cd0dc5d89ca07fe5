// The augmented-Lagrangian back-ends (ceres-al, ceres-penalty, gsl-al) on the small problems of
// their tests (tests/problems.hpp): time per solve, and as counters what each solve reached: outer
// iterations, largest distance to the known optimum, largest constraint violation, and exit
// (0 Success; else the SolverExit's position in problem.hpp). These are the numbers behind the
// comparison of the three in their tests' comments.
//   build/bench_auglag --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "iss/solvers/augmented_lagrangian.hpp"
#include "problems.hpp"

namespace {

using namespace iss::test;

// The options of test_augmented_lagrangian.cpp: the workbench's optimality tolerance, a tight
// feasibility one, 60 outer iterations unless a budget is given.
iss::SolverOptions options(int max_iterations) {
  iss::SolverOptions o;
  o.tolerance = 1e-8;
  o.constraint_tolerance = 1e-10;
  o.max_iterations = max_iterations;
  o.time_limit_s = 60;
  return o;
}

double distance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

template <class MakeProblem>
void BM_Solve(benchmark::State& state, iss::SolveFunction solve, MakeProblem make, int budget) {
  iss::SolverReport r;
  std::vector<double> optimum;
  double violation = 0;
  for (auto _ : state) {
    auto p = make();
    r = solve(p, options(budget), nullptr);
    optimum = p.optimum();
    violation = constraint_violation(p, r.x);
    benchmark::DoNotOptimize(r.x.data());
  }
  state.counters["outer_iterations"] = r.iterations;
  state.counters["error"] = distance(r.x, optimum);
  state.counters["violation"] = violation;
  state.counters["exit"] = static_cast<double>(r.exit);
}

const std::vector<double> kA5{0.9, -0.5, 0.7, 0.3, -0.4};
const std::vector<double> kX5{0.5, 0.5, 0.5, 0.5, 0.5};

auto sphere() { return SphereProjection(kA5, kX5, {}); }
auto circles() {
  return CirclePairs({1.3, 0.4, -0.2, 0.9, 0.05, -0.8, -1.1, -0.6}, {1, 0, 0, 1, 0.5, -0.5, -1.2, 0.1});
}
auto sphere_plane() { return SpherePlane({0.8, -0.3, 0.6, 0.1}, {0.2, 0.2, 0.2, 0.2}, 0.5); }
// HS6 and the linear function on the circle, with optimum() like the distance problems.
struct HS6Problem : HS6 {
  std::vector<double> optimum() const { return x_star; }
};
struct LinearOnCircleProblem : LinearOnCircle {
  std::vector<double> optimum() const { return {-1.0, -1.0}; }
};
auto hs6() { return HS6Problem(); }
auto linear_circle() { return LinearOnCircleProblem(); }

#define ISS_BENCH_ALL_PROBLEMS(name, solve)                                                               \
  BENCHMARK_CAPTURE(BM_Solve, name##_sphere, solve, sphere, 60)->Unit(benchmark::kMicrosecond);           \
  BENCHMARK_CAPTURE(BM_Solve, name##_sphere_budget7, solve, sphere, 7)->Unit(benchmark::kMicrosecond);    \
  BENCHMARK_CAPTURE(BM_Solve, name##_circles, solve, circles, 60)->Unit(benchmark::kMicrosecond);         \
  BENCHMARK_CAPTURE(BM_Solve, name##_sphere_plane, solve, sphere_plane, 60)->Unit(benchmark::kMicrosecond); \
  BENCHMARK_CAPTURE(BM_Solve, name##_hs6, solve, hs6, 60)->Unit(benchmark::kMicrosecond)

#if ISS_WITH_CERES
ISS_BENCH_ALL_PROBLEMS(ceres_al, iss::solve_with_ceres_al);
ISS_BENCH_ALL_PROBLEMS(ceres_penalty, iss::solve_with_ceres_penalty);
#endif
#if ISS_WITH_GSL
ISS_BENCH_ALL_PROBLEMS(gsl_al, iss::solve_with_gsl_al);
// Not a least-squares energy: gsl-al only.
BENCHMARK_CAPTURE(BM_Solve, gsl_al_linear_circle, iss::solve_with_gsl_al, linear_circle, 60)
    ->Unit(benchmark::kMicrosecond);
#endif

}  // namespace

BENCHMARK_MAIN();
