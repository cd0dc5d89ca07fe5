list(APPEND CMAKE_MODULE_PATH /usr/lib/cmake/Catch2)
include(Catch)
# Every tests/test_*.cpp is part of the suite.
file(GLOB ISS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(iss_tests main.cpp ${ISS_TEST_SOURCES})
target_link_libraries(iss_tests PRIVATE iss_core iss_solvers iss_studies Catch2::Catch2 GSL::gsl)
target_compile_definitions(iss_tests PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(iss_tests WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The study scripts' own numerics (Richardson extrapolation, elliptic integrals), with the system
# Python and its standard library only, so the suite needs no virtual environment.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME "accuracy.py: elliptic integrals, case-study elasticas and Richardson extrapolation"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/studies/figures/test_accuracy.py)
  add_test(NAME "pick_best.py: the tuning study's selection rule"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/studies/tuning/test_pick_best.py)
  add_test(NAME "output_file.py: the scripts' writer refuses devices, FIFOs, directories, follows links, survives a full disk"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/test_output_file.py)
  add_test(NAME "metamorphic.py: the case study's five twins agree with it, newton and ipopt-exact"
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/stress/test_metamorphic.py $<TARGET_FILE:iss>)
endif()
