# libFuzzer targets for the scene reader (fuzz_scene_reader.cpp) and the result reader
# (fuzz_result_reader.cpp). Needs clang.
#
# Two ways in:
#  - as part of the project: option ISS_BUILD_FUZZERS, with `add_subdirectory(fuzz)` in the top
#    CMakeLists.txt behind it, configured with CMAKE_CXX_COMPILER=clang++;
#  - standalone, which scripts/run-fuzzer.sh uses: cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++
# Either way the readers' sources (core/scene.cpp, core/section.cpp; core/result_reader.cpp) are
# compiled into the targets themselves, so that they carry libFuzzer's coverage instrumentation and
# the sanitizers.
cmake_minimum_required(VERSION 3.25)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(iss_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
  endif()
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(nlohmann_json REQUIRED)
  set(ISS_BUILD_FUZZERS ON)
endif()

option(ISS_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
if(ISS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "iss: ISS_BUILD_FUZZERS needs clang (libFuzzer); configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (Debian packages clang, libclang-rt-14-dev)")
  endif()
  set(ISS_CORE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../core)
  function(iss_fuzz_target name)
    add_executable(${name} ${ARGN})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../include)
    target_link_libraries(${name} PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer
                                           -fno-sanitize-recover=undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  endfunction()
  iss_fuzz_target(fuzz_scene_reader fuzz_scene_reader.cpp ${ISS_CORE_DIR}/scene.cpp ${ISS_CORE_DIR}/section.cpp)
  iss_fuzz_target(fuzz_result_reader fuzz_result_reader.cpp ${ISS_CORE_DIR}/result_reader.cpp)
endif()
