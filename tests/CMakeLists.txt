list(APPEND CMAKE_MODULE_PATH ${Catch2_DIR})
include(Catch)
# Every tests/test_*.cpp is part of the suite, less the files of the back-ends this build leaves out;
# the test cases elsewhere that need one carry its tag (backends.hpp), hidden when it is absent.
file(GLOB ISS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(NOT ISS_WITH_IPOPT)
  list(REMOVE_ITEM ISS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_ipopt.cpp)
endif()
if(NOT ISS_WITH_NLOPT)
  list(REMOVE_ITEM ISS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_nlopt.cpp)
endif()
if(NOT ISS_WITH_CERES AND NOT ISS_WITH_GSL)
  list(REMOVE_ITEM ISS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_augmented_lagrangian.cpp)
endif()
if(ISS_SANITIZE)
  # The sanitizer suite (scripts/run-sanitizers.sh) leaves out the two solver-bound groups, every
  # back-end on the case study and the regression energies: they take most of the suite's time under
  # the sanitizers and exercise no code the other tests do not.
  list(REMOVE_ITEM ISS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_backends.cpp
                                    ${CMAKE_CURRENT_SOURCE_DIR}/test_regression.cpp)
endif()
add_executable(iss_tests main.cpp ${ISS_TEST_SOURCES})
# The test cases' own code (set-up, assertions) at -O1 in the optimised builds: the code under test
# keeps its libraries' flags, and the tests compile much faster than at -O3 (docs/ci.md).
target_compile_options(iss_tests PRIVATE $<$<CONFIG:Release,RelWithDebInfo,MinSizeRel>:-O1>)
# main.cpp is Catch2's test runner, none of this project's code: compiled with -O1 (it is the largest
# file of the build and its speed does not matter), and without the sanitizers' instrumentation.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS "-O1;$<$<BOOL:${ISS_SANITIZE}>:-fno-sanitize=all>")
# GSL for the exact elastica's elliptic integrals (case_study.hpp), whatever ISS_WITH_GSL says.
target_link_libraries(iss_tests PRIVATE iss_solvers iss_studies Catch2::Catch2 GSL::gsl)
target_compile_definitions(iss_tests PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             $<$<BOOL:${ISS_SANITIZE}>:ISS_UNDER_SANITIZERS>)
if(ISS_PRECOMPILE_HEADERS)
  # main.cpp defines CATCH_CONFIG_MAIN before its include, so it must not see a precompiled Catch.
  target_precompile_headers(iss_tests PRIVATE <catch2/catch.hpp> <Eigen/Dense> <Eigen/Sparse> <nlohmann/json.hpp>
                                              <vector> <string>)
  set_source_files_properties(main.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()
# The test files in unity batches; main.cpp, Catch's runner with CATCH_CONFIG_MAIN, on its own.
set_source_files_properties(main.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
iss_unity_build(iss_tests)
catch_discover_tests(iss_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The study scripts' own numerics (Richardson extrapolation, elliptic integrals) and their reader of
# the study tables, with the system Python and its standard library only, so the suite needs no
# virtual environment.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME "accuracy.py: elliptic integrals, case-study elasticas and Richardson extrapolation"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/studies/figures/test_accuracy.py)
  add_test(NAME "study_csv.py: reads the header rows of docs/studies.md and refuses others"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/studies/figures/test_study_csv.py)
  add_test(NAME "pick_best.py: the tuning study's selection rule"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/studies/tuning/test_pick_best.py)
  add_test(NAME "output_file.py: the scripts' writer refuses devices, FIFOs, directories, follows links, survives a full disk"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/test_output_file.py)
  if(ISS_WITH_IPOPT)  # it runs ipopt-exact too
    add_test(NAME "metamorphic.py: the case study's five twins agree with it, newton and ipopt-exact"
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/stress/test_metamorphic.py $<TARGET_FILE:iss>)
  endif()
endif()

# The installed package as another project sees it: this build installed into build/test-install,
# then tests/consumer configured with find_package(iss CONFIG REQUIRED), built, and run on a scene.
# (Not under the sanitizers: the consumer is built without them.)
if(NOT ISS_SANITIZE AND ISS_INSTALL)
  set(ISS_TEST_PREFIX ${CMAKE_BINARY_DIR}/test-install)
  add_test(NAME "package: cmake --install into build/test-install"
           COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DPREFIX=${ISS_TEST_PREFIX}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/install.cmake)
  set(consumer_options -DCMAKE_PREFIX_PATH=${ISS_TEST_PREFIX} -DCMAKE_BUILD_TYPE=Release
                       -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
  if(CMAKE_CXX_COMPILER_LAUNCHER)
    list(APPEND consumer_options -DCMAKE_CXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
  endif()
  add_test(NAME "package: tests/consumer finds the installed iss, builds and solves case-study-v1 with newton"
           COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumer
                   ${CMAKE_BINARY_DIR}/consumer --build-generator ${CMAKE_GENERATOR} --build-noclean
                   --build-options ${consumer_options}
                   --test-command iss_consumer ${PROJECT_SOURCE_DIR}/studies/scenes/case-study-v1.json)
  set_tests_properties("package: cmake --install into build/test-install" PROPERTIES
                       FIXTURES_SETUP iss_installed LABELS package)
  set_tests_properties("package: tests/consumer finds the installed iss, builds and solves case-study-v1 with newton"
                       PROPERTIES FIXTURES_REQUIRED iss_installed LABELS package)
endif()
