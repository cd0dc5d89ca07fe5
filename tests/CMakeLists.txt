list(APPEND CMAKE_MODULE_PATH /usr/lib/cmake/Catch2)
include(Catch)
add_executable(iss_tests
  main.cpp
  test_section.cpp
  test_rod_derivatives.cpp
  test_rod_exact_energies.cpp
)
target_link_libraries(iss_tests PRIVATE iss_core Catch2::Catch2)
target_compile_definitions(iss_tests PRIVATE ISS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(iss_tests)
