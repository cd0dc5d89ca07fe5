# Finds every dependency from its Debian 12 package. A missing one stops the configure step with
# the name of the package to install (scripts/install-deps.sh installs them all), and, for an
# optional back-end, the option that builds without it.
find_package(PkgConfig QUIET)

function(iss_require_package name debian)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "iss: ${name} not found. Install the Debian package '${debian}' "
                        "(apt-get install ${debian}, or run scripts/install-deps.sh).")
  endif()
endfunction()

function(iss_require_backend_package option name debian)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR "iss: ${name} not found. Install the Debian package '${debian}' "
                        "(apt-get install ${debian}, or run scripts/install-deps.sh), or configure with "
                        "-D${option}=OFF to build without its back-ends.")
  endif()
endfunction()

# The model (iss::core).
iss_require_package(Eigen3 libeigen3-dev 3.4 NO_MODULE)
iss_require_package(nlohmann_json nlohmann-json3-dev)
# std::thread for the pipeline's parallel subproblems (part of libc on Debian 12, -pthread elsewhere).
find_package(Threads REQUIRED)
include(IssSuiteSparse)
if(NOT TARGET iss::suitesparse)
  message(FATAL_ERROR "iss: SuiteSparse SPQR/CHOLMOD not found. Install the Debian package 'libsuitesparse-dev'.")
endif()

# The optional back-ends (iss::solvers).
if(ISS_WITH_GSL)
  iss_require_backend_package(ISS_WITH_GSL GSL libgsl-dev)
endif()
if(ISS_WITH_NLOPT)
  iss_require_backend_package(ISS_WITH_NLOPT NLopt libnlopt-cxx-dev)
  # NLopt's Debian package installs two configs (C and C++ builds); either provides nlopt.hpp.
  if(TARGET NLopt::nlopt_cxx)
    set(ISS_NLOPT_TARGET NLopt::nlopt_cxx)
  else()
    set(ISS_NLOPT_TARGET NLopt::nlopt)
  endif()
endif()
if(ISS_WITH_CERES)
  iss_require_backend_package(ISS_WITH_CERES Ceres libceres-dev)
endif()
if(ISS_WITH_IPOPT)
  if(NOT PKG_CONFIG_FOUND)
    message(FATAL_ERROR "iss: pkg-config not found (it finds Ipopt). Install the Debian package 'pkg-config', "
                        "or configure with -DISS_WITH_IPOPT=OFF.")
  endif()
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
  if(NOT IPOPT_FOUND)
    message(FATAL_ERROR "iss: Ipopt not found through pkg-config 'ipopt'. Install the Debian package "
                        "'coinor-libipopt-dev', or configure with -DISS_WITH_IPOPT=OFF.")
  endif()
endif()

# The command line, the tests and the benchmarks.
if(ISS_BUILD_CLI)
  iss_require_package(CLI11 libcli11-dev)
endif()
if(ISS_BUILD_TESTS)
  iss_require_package(Catch2 catch2)
  # The tests' own exact references (complete elliptic integrals), whatever ISS_WITH_GSL says.
  iss_require_package(GSL libgsl-dev)
endif()
if(ISS_BUILD_BENCHMARKS)
  iss_require_package(benchmark libbenchmark-dev)
endif()
