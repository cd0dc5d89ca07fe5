# A project that uses the installed iss package, as the README's test command builds it
# (tests/CMakeLists.txt): find_package, link iss::solvers, solve a scene.
cmake_minimum_required(VERSION 3.25)
project(iss_consumer LANGUAGES CXX)
find_package(iss 0.1 CONFIG REQUIRED)
add_executable(iss_consumer main.cpp)
target_link_libraries(iss_consumer PRIVATE iss::solvers)
