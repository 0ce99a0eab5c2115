# Checks of the project as a whole (not of one area's code, which tests/ holds):
#   config_reference   `rheodem keys` equals docs/config.md
add_test(NAME config_reference
         COMMAND ${CMAKE_COMMAND} -DRHEODEM_EXE=$<TARGET_FILE:rheodem> -DREFERENCE=${CMAKE_SOURCE_DIR}/docs/config.md
                 -DOUT=${CMAKE_BINARY_DIR}/config_keys.md -P ${CMAKE_SOURCE_DIR}/cmake/check_config_reference.cmake)
#   install_check      cmake --install into a temporary prefix, then --version and a tiny scene
#                      run by the installed program from another directory
add_test(NAME install_check
         COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DPREFIX=${CMAKE_BINARY_DIR}/install_check/prefix
                 -DWORK=${CMAKE_BINARY_DIR}/install_check/elsewhere -P ${CMAKE_SOURCE_DIR}/cmake/check_install.cmake)
set_tests_properties(install_check PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
#   layering           the source folders' includes form no cycle, and no folder includes one
#                      above it (core < contact < parallel < engine < boundaries < analysis <
#                      cases < sweeps < app; docs/contributing.md)
find_program(RHEODEM_PYTHON NAMES python3)
if(RHEODEM_PYTHON)
  add_test(NAME layering COMMAND ${RHEODEM_PYTHON} ${CMAKE_SOURCE_DIR}/cmake/check_layering.py ${CMAKE_SOURCE_DIR})
endif()
