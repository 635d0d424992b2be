# CTest entry `install`: installs the build into a temporary prefix, checks the
# layout, then configures, builds and runs examples/tune_robot against it with
# find_package(ddtune). Run by CMakeLists.txt with -DBUILD_DIR, -DSOURCE_DIR, -DCXX.
set(work ${BUILD_DIR}/install-test)
set(prefix ${work}/prefix)
file(REMOVE_RECURSE ${work})

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install test: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(run_out "${out}" PARENT_SCOPE)
endfunction()

run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
file(GLOB_RECURSE config ${prefix}/*/ddtuneConfig.cmake)
file(GLOB_RECURSE version ${prefix}/*/ddtuneConfigVersion.cmake)
file(GLOB_RECURSE libs ${prefix}/*/libddtune_*.a)
foreach(f include/ddtune/core/params.h include/ddtune/tuner/search/tuner.h include/ddtune/experiments/config/tuning_config.h
          bin/ddtune share/ddtune/robots/paper.json share/ddtune/tuning/default.json)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install test: ${prefix}/${f} was not installed")
  endif()
endforeach()
list(LENGTH libs nlibs)
if(NOT config OR NOT version OR NOT nlibs EQUAL 8)
  message(FATAL_ERROR "install test: want ddtuneConfig.cmake, its version file and 8 libraries; got "
                      "'${config}' '${version}' '${libs}'")
endif()
run("installed ddtune --version" ${prefix}/bin/ddtune --version)
if(NOT run_out MATCHES "^ddtune [0-9]")
  message(FATAL_ERROR "install test: ddtune --version printed '${run_out}'")
endif()

run("configuring the example" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/tune_robot -B ${work}/example
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run("building the example" ${CMAKE_COMMAND} --build ${work}/example -j2)
run("running the example" ${work}/example/tune_robot)
if(NOT run_out MATCHES "LN_BOBYQA: cost [0-9.e+-]+, merit" OR NOT run_out MATCHES "gains: K1 ")
  message(FATAL_ERROR "install test: unexpected example output:\n${run_out}")
endif()
message(STATUS "install test: installed into ${prefix}, built and ran the example:\n${run_out}")
file(REMOVE_RECURSE ${work})
