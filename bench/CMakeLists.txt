# Google Benchmark programs (build/bench_rod, build/bench_pipeline). Never run by the tests: timings
# are reported, not asserted.
add_executable(bench_rod bench_rod.cpp)
target_link_libraries(bench_rod PRIVATE iss_core benchmark::benchmark)
add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE iss_solvers benchmark::benchmark)
target_compile_definitions(bench_pipeline PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(bench_reference bench_reference.cpp)
target_link_libraries(bench_reference PRIVATE iss_core benchmark::benchmark)
target_compile_definitions(bench_reference PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
