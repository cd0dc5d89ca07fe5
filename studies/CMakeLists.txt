# The study runner: combinations of scenes, back-ends and options, results/<study>/.
add_library(iss_studies STATIC src/study.cpp)
target_include_directories(iss_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(iss_studies PUBLIC iss_core iss_solvers)
