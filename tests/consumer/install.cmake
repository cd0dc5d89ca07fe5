# cmake -DBUILD=<build tree> -DPREFIX=<prefix> -P install.cmake: installs the build into a fresh prefix,
# so that the consumer sees exactly what the install rules put there and nothing left from before.
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD}" --prefix "${PREFIX}" COMMAND_ERROR_IS_FATAL ANY)
