# iss_unity_build(<target>): with ISS_UNITY_BUILD on, compiles the target's C++ sources as
# ISS_UNITY_FILES unity files (CMake's UNITY_BUILD, each an #include of a batch of the sources).
# The largest targets (core, the tests) spend most of their compile time instantiating the same
# Eigen, nlohmann::json and Catch2 templates in every file; a unity file instantiates them once.
# Sources marked SKIP_UNITY_BUILD_INCLUSION are compiled on their own and not counted.
# docs/ci.md has the measured effect on the build.
function(iss_unity_build target)
  if(NOT ISS_UNITY_BUILD)
    return()
  endif()
  if(NOT ISS_UNITY_FILES MATCHES "^[1-9][0-9]*$")
    message(FATAL_ERROR "ISS_UNITY_FILES is '${ISS_UNITY_FILES}': it must be a positive whole number")
  endif()
  get_target_property(sources ${target} SOURCES)
  set(count 0)
  foreach(source IN LISTS sources)
    get_source_file_property(skip ${source} SKIP_UNITY_BUILD_INCLUSION)
    if(source MATCHES "\\.cpp$" AND NOT skip)
      math(EXPR count "${count} + 1")
    endif()
  endforeach()
  math(EXPR batch "(${count} + ${ISS_UNITY_FILES} - 1) / ${ISS_UNITY_FILES}")
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${batch})
endfunction()
