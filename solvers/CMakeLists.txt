# Back-ends: one file pair each, all behind iss::Problem and the registry in registry.hpp.
add_library(iss_solvers STATIC registry.cpp)
target_include_directories(iss_solvers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(iss_solvers PUBLIC iss_core)
