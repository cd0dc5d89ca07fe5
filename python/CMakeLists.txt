# The native module iss._iss of the Python package (docs/python.md), linked against the same
# iss::solvers and iss::core targets as the iss command: no second build of the model.
# scikit-build-core installs it into the wheel (COMPONENT python, pyproject.toml); in a developer
# build (scripts/run-tests.sh) it is built with everything else in build/.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT nanobind_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT RESULT_VARIABLE nanobind_found)
  if(NOT nanobind_found EQUAL 0)
    message(FATAL_ERROR "iss: ISS_BUILD_PYTHON needs nanobind in ${Python_EXECUTABLE} "
                        "(pip install -r python/requirements.txt, or configure with -DPython_EXECUTABLE=.venv/bin/python)")
  endif()
endif()
find_package(nanobind CONFIG REQUIRED)

# A shared module links the static libraries, so their code must be position-independent.
set_target_properties(iss_core iss_solvers PROPERTIES POSITION_INDEPENDENT_CODE ON)

nanobind_add_module(_iss NB_STATIC src/module.cpp src/internal_forces.cpp)
target_link_libraries(_iss PRIVATE iss_solvers)
install(TARGETS _iss LIBRARY DESTINATION iss COMPONENT python)
