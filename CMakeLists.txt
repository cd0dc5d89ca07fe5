cmake_minimum_required(VERSION 3.25)
project(iss VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Form-finding of interlaced space structures, and a workbench for the solvers behind it")

# The C++ standard is a usage requirement of the libraries (target_compile_features in core/), not a
# global setting; -std=c++20 rather than gnu++20 for this project's own targets.
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# Tests and benchmarks are this project's own business: off when iss is pulled into another build,
# and in a fresh `pip install .` (scikit-build-core defines SKBUILD), which needs only the Python
# module. A build directory configured before keeps its cached choices (scripts/run-tests.sh builds
# the package in build/, with everything on).
set(ISS_OWN_PARTS ${PROJECT_IS_TOP_LEVEL})
set(ISS_PYTHON_DEFAULT OFF)
if(DEFINED SKBUILD)
  set(ISS_OWN_PARTS OFF)
  set(ISS_PYTHON_DEFAULT ON)
endif()
option(ISS_BUILD_TESTS "Build the Catch2 test suite" ${ISS_OWN_PARTS})
option(ISS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${ISS_OWN_PARTS})
option(ISS_BUILD_CLI "Build the iss command and the study runner" ${ISS_OWN_PARTS})
option(ISS_BUILD_PYTHON "Build the Python module iss._iss (python/; nanobind, found through Python_EXECUTABLE)"
       ${ISS_PYTHON_DEFAULT})
option(ISS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ISS_PRECOMPILE_HEADERS "Precompile the heavy third-party headers (Eigen, Catch2)" ON)
# A fresh build's time goes mostly to instantiating the same templates in every file of core and
# the tests; unity files do that once per batch (cmake/IssUnityBuild.cmake). OFF for incremental
# work on one file, where a unity build recompiles the whole batch.
option(ISS_UNITY_BUILD "Compile core and the tests as a few unity files each" ON)
set(ISS_UNITY_FILES 2 CACHE STRING "Unity files per target with ISS_UNITY_BUILD (at least the build's parallel jobs)")
option(ISS_INSTALL "Install rules and the CMake package (find_package(iss))" ${ISS_OWN_PARTS})
# Optional back-ends: each OFF removes its sources, its dependency and its registry entries; the
# model, newton, the CLI and the tests of everything else build and pass without it.
option(ISS_WITH_IPOPT "Back-ends ipopt-exact and ipopt-lbfgs (Ipopt, pkg-config 'ipopt')" ON)
option(ISS_WITH_NLOPT "Back-ends nlopt-slsqp and nlopt-auglag (NLopt)" ON)
option(ISS_WITH_CERES "Back-ends ceres-al and ceres-penalty (Ceres)" ON)
option(ISS_WITH_GSL "Back-end gsl-al (GSL multimin)" ON)

if(ISS_SANITIZE)
  # UBSan's alignment and null checks make g++ 12 spend many minutes on the fixed-size jets of
  # core/reference_stencils.cpp and core/reference_constraints.cpp (measured on this code: >300 s,
  # 28 s without them). Both are covered anyway: Eigen's fixed-size types are aligned by
  # construction, and a null dereference still stops the run through ASan's SEGV report. -g1 keeps
  # line tables for the stack traces. The pointer-overflow and object-size checks are left out too:
  # they instrument every pointer step of Eigen's loops, about a third of this build's compile time.
  # An access outside its object is ASan's finding (redzones around every heap, stack and global
  # object), and pointer-overflow's own case, address arithmetic wrapping around the address space,
  # is one no index of this code comes near.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null,pointer-overflow,object-size
                      -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g1)
  add_link_options(-fsanitize=address,undefined)
  # Eigen picks its allocator by a macro: under ASan it assumes malloc is not 16-byte aligned and
  # uses its hand-made aligned blocks, while Debian's static libceres.a (not instrumented) carries
  # plain-malloc copies of the same inline Eigen templates. The linker keeps one copy of each (for
  # minimum_degree_ordering, Ceres's), so a block reallocated by one rule was freed by the other, a
  # heap-buffer-overflow report in KktSystem. ASan's malloc and realloc are 16-byte aligned, so the
  # plain rule is right here too, and it makes every copy the same code.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(IssDependencies)
include(IssUnityBuild)
include(GNUInstallDirs)

# All three layers write their executables to the top of the build tree (build/iss).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_compile_options(-Wall -Wextra -Wpedantic)

add_subdirectory(core)
add_subdirectory(solvers)
if(ISS_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(ISS_BUILD_CLI)
  add_subdirectory(studies)
  add_subdirectory(cli)
endif()

option(ISS_BUILD_FUZZERS "Build the libFuzzer targets (needs clang; scripts/run-fuzzer.sh)" OFF)
if(ISS_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(ISS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(ISS_BUILD_TESTS)
  if(NOT ISS_BUILD_CLI)
    message(FATAL_ERROR "iss: ISS_BUILD_TESTS needs ISS_BUILD_CLI (the tests drive the study runner and the CLI)")
  endif()
  enable_testing()
  add_subdirectory(tests)
endif()

if(ISS_INSTALL)
  include(IssInstall)
endif()
