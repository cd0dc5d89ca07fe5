# The `iss` command: solve, check, study, solvers, reference-energies.
add_executable(iss main.cpp)
# iss_solvers first (it brings iss_core): see solvers/CMakeLists.txt on the order of GSL.
target_link_libraries(iss PRIVATE iss_solvers iss_studies CLI11::CLI11)
target_compile_definitions(iss PRIVATE ISS_VERSION="${PROJECT_VERSION}")
# `iss export` runs the Python package's exporter with the Python the module is built for.
if(ISS_BUILD_PYTHON)
  target_compile_definitions(iss PRIVATE ISS_PYTHON_DEFAULT="${Python_EXECUTABLE}")
endif()
