# The rod and constraint model, the problem interface, scenes and the stage pipeline.
# Knows nothing of any solver: back-ends plug in through SolveFunction (problem.hpp).
add_library(iss_core STATIC
  section.cpp
  rod.cpp
  free_energy.cpp
  reference_frames.cpp
  reference_stencils.cpp
  reference_constraints.cpp
  constraints.cpp
  problem.cpp
  scene.cpp
  stage_problem.cpp
  verdict.cpp
  stages.cpp
  pipeline.cpp
  stage_cache.cpp
  accuracy.cpp
  result_io.cpp
  output_file.cpp
  result_reader.cpp
  check.cpp
  dense_multipliers.cpp
  stability.cpp
  reference_stage_problem.cpp
  kkt_system.cpp
  supernodal_ldlt.cpp
  edge_stage_problem.cpp
  sparsity_slots.cpp
  refinement.cpp
  planar_elastica_problem.cpp
  generators.cpp
)
add_library(iss::core ALIAS iss_core)
set_target_properties(iss_core PROPERTIES EXPORT_NAME core)
iss_unity_build(iss_core)
# The public headers (include/iss/, #include "iss/problem.hpp") use C++20 (std::span, concepts).
target_compile_features(iss_core PUBLIC cxx_std_20)
target_include_directories(iss_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                           $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
                                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Eigen and nlohmann::json appear in the public headers; SuiteSparse only in verdict.cpp (SPQR) and
# kkt_system.cpp (CHOLMOD's nested dissection).
target_link_libraries(iss_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PRIVATE iss::suitesparse)
if(ISS_PRECOMPILE_HEADERS)
  target_precompile_headers(iss_core PRIVATE <Eigen/Dense> <Eigen/Sparse> <nlohmann/json.hpp> <vector> <string>)
endif()
