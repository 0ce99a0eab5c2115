# Checks of the project as a whole (not of one area's code, which tests/ holds):
#   config_reference   `rheodem keys` equals docs/config.md
add_test(NAME config_reference
         COMMAND ${CMAKE_COMMAND} -DRHEODEM_EXE=$<TARGET_FILE:rheodem> -DREFERENCE=${CMAKE_SOURCE_DIR}/docs/config.md
                 -DOUT=${CMAKE_BINARY_DIR}/config_keys.md -P ${CMAKE_SOURCE_DIR}/cmake/check_config_reference.cmake)
