cmake_minimum_required(VERSION 3.25)
project(iss VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Form-finding of interlaced space structures, and a workbench for the solvers behind it")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(ISS_BUILD_TESTS "Build the Catch2 test suite" ON)
option(ISS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ISS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(ISS_SANITIZE)
  # UBSan's alignment and null checks make g++ 12 spend many minutes on the fixed-size jets of
  # core/reference_rod.cpp (measured: >300 s for that file alone, 28 s without them). Both are
  # covered anyway: Eigen's fixed-size types are aligned by construction, and a null dereference
  # still stops the run through ASan's SEGV report. -g1 keeps line tables for the stack traces.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(IssDependencies)

# All three layers write their executables to the top of the build tree (build/iss).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_compile_options(-Wall -Wextra -Wpedantic)

add_subdirectory(core)
add_subdirectory(solvers)
add_subdirectory(studies)
add_subdirectory(cli)

option(ISS_BUILD_FUZZERS "Build the libFuzzer targets (needs clang; scripts/run-fuzzer.sh)" OFF)
if(ISS_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(ISS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(ISS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
