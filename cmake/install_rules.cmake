# cmake --install BUILD --prefix P installs
#   P/bin/rheodem                              the program
#   P/share/rheodem/cases/<scene>/*.toml        the scene configs (run them from any directory:
#                                               output files are written to the working directory)
#   P/share/rheodem/tools/*.py                  the Python plot and report tools (each has --help)
#   P/share/doc/rheodem/                        README.md and docs/ (config reference included)
include(GNUInstallDirs)
# The installed program finds MPI and HDF5 where it was linked against them (Debian keeps the
# parallel HDF5 off the default search path), and the build tree's binary is installed as is.
set_target_properties(rheodem PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE BUILD_WITH_INSTALL_RPATH TRUE)
install(TARGETS rheodem RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY cases/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rheodem/cases FILES_MATCHING PATTERN "*.toml")
file(GLOB _rheodem_tools ${CMAKE_SOURCE_DIR}/tools/*.py)
install(PROGRAMS ${_rheodem_tools} DESTINATION ${CMAKE_INSTALL_DATADIR}/rheodem/tools)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
