// Energy-plus-gradient cost of one Bishop-frame strand against its number of edges.
// Linear cost shows as a constant time per edge (counter "per_edge").
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "iss/rod.hpp"

namespace {

struct Strand {
  iss::BishopRod rod;
  std::vector<double> q;
};

// A smooth helix-like strand with twist: every term of the energy is active.
Strand make_strand(int n) {
  iss::RodParameters p{n, 6.0 / n, {13500.0, 21.6, 33.23}, iss::Vec3::UnitX(), iss::Vec3::UnitY()};
  iss::BishopRod rod(p);
  std::vector<double> q(rod.num_dofs());
  for (int i = 0; i <= n; ++i) {
    const double s = 6.0 * i / n;
    q[3 * i] = s;
    q[3 * i + 1] = 0.3 * std::sin(2.0 * s);
    q[3 * i + 2] = 0.5 * std::sin(s);
  }
  for (int j = 0; j < n; ++j) q[rod.theta_dof(j)] = 0.8 * j / n;
  return {rod, q};
}

void BM_EnergyAndGradient(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Strand s = make_strand(n);
  iss::RodState st;
  std::vector<double> g(s.rod.num_dofs());
  for (auto _ : state) {
    iss::evaluate_state(s.rod, s.q, st);
    auto E = iss::energy_and_gradient(s.rod, st, g);
    benchmark::DoNotOptimize(E);
    benchmark::DoNotOptimize(g.data());
  }
  state.counters["per_edge"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * n, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_EnergyAndGradient)->Arg(21)->Arg(210)->Arg(2100)->Arg(21000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
