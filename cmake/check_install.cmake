# ctest install_check: installs the build into a fresh prefix, then runs the installed program
# from another directory: --version, and a tiny simple-shear scene from the installed configs.
# cmake -DBUILD=... -DPREFIX=... -DWORK=... -P check_install.cmake
file(REMOVE_RECURSE ${PREFIX} ${WORK})
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${PREFIX} OUTPUT_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install ${BUILD} --prefix ${PREFIX} failed (exit ${rc})")
endif()
set(exe ${PREFIX}/bin/rheodem)
set(scene ${PREFIX}/share/rheodem/cases/simple_shear/default.toml)
foreach(f ${exe} ${scene} ${PREFIX}/share/rheodem/cases/split_bottom/default.toml
        ${PREFIX}/share/rheodem/tools/plot_cg.py ${PREFIX}/share/doc/rheodem/config.md)
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()

execute_process(COMMAND ${exe} --version WORKING_DIRECTORY ${WORK} OUTPUT_VARIABLE version RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT version MATCHES "^rheodem [0-9]")
  message(FATAL_ERROR "installed rheodem --version: exit ${rc}, output '${version}'")
endif()

# The default scene made tiny (128 particles, 0.4 of strain): seconds on one core.
execute_process(COMMAND ${exe} run ${scene} -o tiny.h5 --set particles.count=128 --set shear.inertial_number=0.05
                        --set preparation.pressure_tolerance=0.1 --set run.strain=0.4 --set steady.min_strain=0.1
                        --set steady.window_strain=0.3
                WORKING_DIRECTORY ${WORK} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "installed rheodem run from ${WORK}: exit ${rc}\n${out}\n${err}")
endif()
if(NOT EXISTS ${WORK}/tiny.h5 OR NOT EXISTS ${WORK}/tiny.xdmf OR NOT out MATCHES "steady state")
  message(FATAL_ERROR "installed rheodem run wrote no tiny.h5 + tiny.xdmf in ${WORK}, or no steady-state summary:\n${out}")
endif()
if(EXISTS /usr/bin/python3)
  execute_process(COMMAND /usr/bin/python3 ${PREFIX}/share/rheodem/tools/plot_cg.py --help OUTPUT_QUIET RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "installed tools/plot_cg.py --help: exit ${rc}")
  endif()
endif()
message(STATUS "installed into ${PREFIX}; ran --version and a tiny scene from ${WORK}")
