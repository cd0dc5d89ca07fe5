# Finds every dependency from its Debian 12 package. A missing one stops the configure step with
# the name of the package to install (scripts/install-deps.sh installs them all).
find_package(PkgConfig QUIET)

function(iss_require_package name debian)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "iss: ${name} not found. Install the Debian package '${debian}' "
                        "(apt-get install ${debian}, or run scripts/install-deps.sh).")
  endif()
endfunction()

iss_require_package(Eigen3 libeigen3-dev 3.4 NO_MODULE)
iss_require_package(nlohmann_json nlohmann-json3-dev)
iss_require_package(CLI11 libcli11-dev)
iss_require_package(GSL libgsl-dev)
iss_require_package(NLopt libnlopt-cxx-dev)
iss_require_package(Ceres libceres-dev)
if(ISS_BUILD_TESTS)
  iss_require_package(Catch2 catch2)
endif()
if(ISS_BUILD_BENCHMARKS)
  iss_require_package(benchmark libbenchmark-dev)
endif()

if(NOT PKG_CONFIG_FOUND)
  message(FATAL_ERROR "iss: pkg-config not found. Install the Debian package 'pkg-config'.")
endif()
pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
if(NOT IPOPT_FOUND)
  message(FATAL_ERROR "iss: Ipopt not found through pkg-config 'ipopt'. Install the Debian package "
                      "'coinor-libipopt-dev'.")
endif()

# SuiteSparse 5 on Debian 12 ships no CMake config; CHOLMOD is found by hand.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(SPQR_LIBRARY spqr)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig)
if(NOT CHOLMOD_INCLUDE_DIR OR NOT CHOLMOD_LIBRARY OR NOT SPQR_LIBRARY OR NOT SUITESPARSECONFIG_LIBRARY)
  message(FATAL_ERROR "iss: SuiteSparse CHOLMOD or SPQR not found. Install the Debian package 'libsuitesparse-dev'.")
endif()
add_library(iss_cholmod INTERFACE)
target_include_directories(iss_cholmod INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(iss_cholmod INTERFACE ${SPQR_LIBRARY} ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

# NLopt's Debian package installs two configs (C and C++ builds); either provides nlopt.hpp.
if(TARGET NLopt::nlopt_cxx)
  set(ISS_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  set(ISS_NLOPT_TARGET NLopt::nlopt)
endif()
