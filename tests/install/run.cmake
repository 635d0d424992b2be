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

# Every installed header compiles alone in a consumer of find_package(ddtune):
# one translation unit a header, including nothing else.
file(GLOB_RECURSE headers RELATIVE ${prefix}/include ${prefix}/include/ddtune/*.h)
list(LENGTH headers nheaders)
if(nheaders LESS 50)
  message(FATAL_ERROR "install test: only ${nheaders} headers installed")
endif()
set(hdir ${work}/headers)
set(units "")
foreach(h ${headers})
  string(MAKE_C_IDENTIFIER ${h} unit)
  file(WRITE ${hdir}/${unit}.cc "#include <${h}>\n")
  list(APPEND units ${unit}.cc)
endforeach()
list(JOIN units " " units)
file(WRITE ${hdir}/CMakeLists.txt "cmake_minimum_required(VERSION 3.20)\nproject(ddtune_headers LANGUAGES CXX)\n"
     "find_package(ddtune 0.1 REQUIRED)\nadd_library(headers OBJECT ${units})\n"
     "target_compile_options(headers PRIVATE -O0 -g0)\ntarget_link_libraries(headers PRIVATE ddtune::ddtune)\n")
run("configuring the header check" ${CMAKE_COMMAND} -S ${hdir} -B ${hdir}/build -DCMAKE_CXX_COMPILER=${CXX}
    -DCMAKE_PREFIX_PATH=${prefix})
run("compiling each installed header alone" ${CMAKE_COMMAND} --build ${hdir}/build -j2)
message(STATUS "install test: ${nheaders} installed headers each compile alone")

run("configuring the example" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/tune_robot -B ${work}/example
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run("building the example" ${CMAKE_COMMAND} --build ${work}/example -j2)
run("running the example" ${work}/example/tune_robot)
if(NOT run_out MATCHES "LN_BOBYQA: cost [0-9.e+-]+, merit" OR NOT run_out MATCHES "gains: K1 ")
  message(FATAL_ERROR "install test: unexpected example output:\n${run_out}")
endif()
message(STATUS "install test: installed into ${prefix}, built and ran the example:\n${run_out}")
file(REMOVE_RECURSE ${work})
