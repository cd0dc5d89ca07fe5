# The `iss` command: solve, check, solvers (and later study).
add_executable(iss main.cpp)
target_link_libraries(iss PRIVATE iss_core iss_solvers iss_studies CLI11::CLI11)
target_compile_definitions(iss PRIVATE ISS_VERSION="${PROJECT_VERSION}")
