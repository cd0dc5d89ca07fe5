# Google Benchmark programs (build/bench_rod). Never run by the tests: timings are reported, not asserted.
add_executable(bench_rod bench_rod.cpp)
target_link_libraries(bench_rod PRIVATE iss_core benchmark::benchmark)
