# ctest config_reference: `rheodem keys` must print exactly docs/config.md, so the config
# reference cannot drift from the table the reader validates against.
# cmake -DRHEODEM_EXE=... -DREFERENCE=docs/config.md -DOUT=... -P check_config_reference.cmake
execute_process(COMMAND ${RHEODEM_EXE} keys OUTPUT_FILE ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "rheodem keys failed (exit ${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT} ${REFERENCE} RESULT_VARIABLE differ)
if(differ)
  message(FATAL_ERROR "docs/config.md differs from `rheodem keys` (${OUT}); regenerate it with "
                      "`build/rheodem keys > docs/config.md` and review the change")
endif()
