# `cmake --install build --prefix P` puts the libraries iss::core and iss::solvers, their headers, the
# iss command and a CMake package into P, so that another project can
#   find_package(iss CONFIG REQUIRED)   # with CMAKE_PREFIX_PATH=P
#   target_link_libraries(app PRIVATE iss::solvers)
# (tests/consumer does exactly this in the test suite).
include(CMakePackageConfigHelpers)
set(ISS_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/iss)

install(TARGETS iss_core iss_solvers EXPORT issTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(TARGET iss)
  install(TARGETS iss RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# The headers of the model and of the back-ends this build has, and the generated config.hpp.
set(iss_absent_headers)
if(NOT ISS_WITH_IPOPT)
  list(APPEND iss_absent_headers PATTERN ipopt_solver.hpp EXCLUDE)
endif()
if(NOT ISS_WITH_NLOPT)
  list(APPEND iss_absent_headers PATTERN nlopt_solvers.hpp EXCLUDE)
endif()
if(NOT ISS_WITH_CERES AND NOT ISS_WITH_GSL)
  list(APPEND iss_absent_headers PATTERN augmented_lagrangian.hpp EXCLUDE)
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/iss DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp" ${iss_absent_headers})
install(FILES ${PROJECT_BINARY_DIR}/include/iss/solvers/config.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/iss/solvers)

install(EXPORT issTargets NAMESPACE iss:: DESTINATION ${ISS_INSTALL_CMAKEDIR})
# Names the package config needs: which back-ends the static iss::solvers links, and which NLopt
# target it was built against.
if(ISS_NLOPT_TARGET)
  set(ISS_PACKAGE_NLOPT_TARGET "${ISS_NLOPT_TARGET}")
else()
  set(ISS_PACKAGE_NLOPT_TARGET NLopt::nlopt_cxx)  # unused: built without NLopt
endif()
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/issConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/issConfig.cmake INSTALL_DESTINATION ${ISS_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/issConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/issConfig.cmake ${PROJECT_BINARY_DIR}/issConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/IssSuiteSparse.cmake
        DESTINATION ${ISS_INSTALL_CMAKEDIR})
