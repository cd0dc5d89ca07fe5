# The rod and constraint model, the problem interface, scenes and the stage pipeline.
# Knows nothing of any solver: back-ends plug in through SolveFunction (problem.hpp).
add_library(iss_core STATIC
  section.cpp
  rod.cpp
  free_energy.cpp
  reference_rod.cpp
  constraints.cpp
  problem.cpp
  scene.cpp
  stage_problem.cpp
  verdict.cpp
  stages.cpp
  pipeline.cpp
  result_io.cpp
  output_file.cpp
  result_reader.cpp
  check.cpp
  stability.cpp
  reference_stage_problem.cpp
  kkt_system.cpp
  edge_stage_problem.cpp
  refinement.cpp
  planar_elastica_problem.cpp
)
# Public headers live in include/iss/ (#include "iss/problem.hpp").
target_include_directories(iss_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(iss_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json GSL::gsl iss_cholmod)
