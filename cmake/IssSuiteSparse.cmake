# SuiteSparseQR and CHOLMOD (the verdict's sparse least squares, core/verdict.cpp) as the imported
# target iss::suitesparse. SuiteSparse 5 on Debian 12 ships no CMake config, so the libraries are found
# by hand; the installed package config includes this file too, because the static iss::core links
# them. Defines nothing when a part is missing (the caller says what to install).
if(NOT TARGET iss::suitesparse)
  find_path(ISS_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(ISS_CHOLMOD_LIBRARY cholmod)
  find_library(ISS_SPQR_LIBRARY spqr)
  find_library(ISS_SUITESPARSECONFIG_LIBRARY suitesparseconfig)
  mark_as_advanced(ISS_CHOLMOD_INCLUDE_DIR ISS_CHOLMOD_LIBRARY ISS_SPQR_LIBRARY ISS_SUITESPARSECONFIG_LIBRARY)
  if(ISS_CHOLMOD_INCLUDE_DIR AND ISS_CHOLMOD_LIBRARY AND ISS_SPQR_LIBRARY AND ISS_SUITESPARSECONFIG_LIBRARY)
    add_library(iss::suitesparse INTERFACE IMPORTED)
    target_include_directories(iss::suitesparse INTERFACE ${ISS_CHOLMOD_INCLUDE_DIR})
    target_link_libraries(iss::suitesparse INTERFACE ${ISS_SPQR_LIBRARY} ${ISS_CHOLMOD_LIBRARY}
                                                     ${ISS_SUITESPARSECONFIG_LIBRARY})
  endif()
endif()
