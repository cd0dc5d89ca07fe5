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
# The augmented-Lagrangian back-ends on the small problems of their tests (tests/problems.hpp).
if(ISS_WITH_CERES OR ISS_WITH_GSL)
  add_executable(bench_auglag bench_auglag.cpp)
  target_link_libraries(bench_auglag PRIVATE iss_solvers benchmark::benchmark)
  target_include_directories(bench_auglag PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()
# newton's iteration split against one factorisation of its KKT matrix (docs/newton-profile.md).
add_executable(bench_newton bench_newton.cpp)
target_link_libraries(bench_newton PRIVATE iss_solvers benchmark::benchmark)
target_compile_definitions(bench_newton PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
