# Back-ends: one file pair each, all behind iss::Problem, picked by name through registry.hpp.
# Knows nothing of studies or scenes.
add_library(iss_solvers STATIC
  registry.cpp
  ipopt_solver.cpp
  newton_solver.cpp
  nlopt_solvers.cpp
  option_reader.cpp
  augmented_lagrangian.cpp
)
target_link_libraries(iss_solvers PUBLIC iss_core
  PRIVATE PkgConfig::IPOPT ${ISS_NLOPT_TARGET} Ceres::ceres GSL::gsl iss_cholmod)
