# Back-ends: one file pair each, all behind iss::Problem, picked by name through registry.hpp.
# Knows nothing of studies or scenes. newton needs nothing beyond Eigen; the others are optional
# (ISS_WITH_IPOPT, _NLOPT, _CERES, _GSL), and iss/solvers/config.hpp says which this build has.
foreach(opt ISS_WITH_IPOPT ISS_WITH_NLOPT ISS_WITH_CERES ISS_WITH_GSL)
  if(${opt})
    set(${opt}_01 1)
  else()
    set(${opt}_01 0)
  endif()
endforeach()
configure_file(${PROJECT_SOURCE_DIR}/cmake/iss_solvers_config.hpp.in
               ${PROJECT_BINARY_DIR}/include/iss/solvers/config.hpp @ONLY)

add_library(iss_solvers STATIC registry.cpp newton_solver.cpp option_reader.cpp)
add_library(iss::solvers ALIAS iss_solvers)
set_target_properties(iss_solvers PROPERTIES EXPORT_NAME solvers)
target_link_libraries(iss_solvers PUBLIC iss_core)
# GSL first. In a program that links iss_solvers before anything else (the iss command, the tests,
# the benchmarks), libgsl is then the first shared library it needs, so GSL's own libgslcblas loads
# before ATLAS's libblas (a dependency of SuiteSparse, Ipopt, Ceres) and provides the process's
# cblas_* symbols, as it did when the committed studies ran: with ATLAS's instead, gsl-al and the
# Ceres back-ends round differently and their unconverged end points move (README, on ATLAS).
if(ISS_WITH_GSL)
  target_link_libraries(iss_solvers PRIVATE GSL::gsl)
endif()
if(ISS_WITH_IPOPT)
  target_sources(iss_solvers PRIVATE ipopt_solver.cpp)
  target_link_libraries(iss_solvers PRIVATE PkgConfig::IPOPT)
endif()
if(ISS_WITH_NLOPT)
  target_sources(iss_solvers PRIVATE nlopt_solvers.cpp)
  target_link_libraries(iss_solvers PRIVATE ${ISS_NLOPT_TARGET})
endif()
if(ISS_WITH_CERES OR ISS_WITH_GSL)
  target_sources(iss_solvers PRIVATE augmented_lagrangian.cpp)
endif()
if(ISS_WITH_CERES)
  target_link_libraries(iss_solvers PRIVATE Ceres::ceres)
endif()
if(ISS_PRECOMPILE_HEADERS)
  target_precompile_headers(iss_solvers PRIVATE <Eigen/Dense> <Eigen/Sparse> <vector> <string>)
endif()
