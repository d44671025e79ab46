# Installing ssmkit like a library: `cmake --install build --prefix P` puts
#   P/lib/libssm.so.1 (+ the libssm.so link), P/include/ssm/ssm.h and ssm.hpp,
#   P/bin/ssmkit and P/bin/ssm-host (which find the library through RUNPATH $ORIGIN/../lib),
#   P/share/ssmkit/models and complexes (found by the programs relative to themselves),
#   P/lib/pkgconfig/ssmkit.pc, P/lib/cmake/ssmkit (find_package(ssmkit) -> ssmkit::ssm),
#   P/lib/python3/dist-packages/ssm.py (the ctypes binding, told where the library is).
# `cpack -G DEB` (from the build directory) makes a Debian package of the same files.
include(CMakePackageConfigHelpers)

install(TARGETS ssm EXPORT ssmkitTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${CMAKE_SOURCE_DIR}/include/ssm/ssm.h ${CMAKE_SOURCE_DIR}/include/ssm/ssm.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ssm)
install(TARGETS ssmkit ssm-host RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/data/models ${CMAKE_SOURCE_DIR}/data/complexes
  DESTINATION ${CMAKE_INSTALL_DATADIR}/ssmkit)
install(FILES ${CMAKE_SOURCE_DIR}/LICENSE ${CMAKE_SOURCE_DIR}/README.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

# CMake package: find_package(ssmkit) gives the imported target ssmkit::ssm (headers + libssm).
set(SSM_CMAKE_PACKAGE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ssmkit)
install(EXPORT ssmkitTargets NAMESPACE ssmkit:: FILE ssmkitTargets.cmake
  DESTINATION ${SSM_CMAKE_PACKAGE_DIR})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/ssmkitConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cmake/ssmkitConfig.cmake INSTALL_DESTINATION ${SSM_CMAKE_PACKAGE_DIR})
# 0.x: a new minor version may change the ABI (CHANGELOG.md), so only the same minor matches.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/ssmkitConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/ssmkitConfig.cmake
  ${CMAKE_BINARY_DIR}/cmake/ssmkitConfigVersion.cmake DESTINATION ${SSM_CMAKE_PACKAGE_DIR})

# pkg-config, relocatable: the prefix is derived from the .pc file's own directory.
file(RELATIVE_PATH SSM_PC_TO_PREFIX "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
string(REGEX REPLACE "/$" "" SSM_PC_TO_PREFIX "${SSM_PC_TO_PREFIX}")
configure_file(${CMAKE_SOURCE_DIR}/cmake/ssmkit.pc.in ${CMAKE_BINARY_DIR}/cmake/ssmkit.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/cmake/ssmkit.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The Python binding: ssm.py with the installed library's absolute path written into it at
# install time (the prefix is only known then: `cmake --install --prefix` may change it).
set(SSM_PYTHON_DIR lib/python3/dist-packages)
install(CODE "
  set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
  set(library \"\${prefix}/${CMAKE_INSTALL_LIBDIR}/libssm.so.1\")
  file(READ \"${CMAKE_SOURCE_DIR}/abi/python/ssm.py\" text)
  string(REPLACE \"_INSTALLED_LIBRARY = None\" \"_INSTALLED_LIBRARY = \\\"\${library}\\\"\"
         text \"\${text}\")
  set(target \"\$ENV{DESTDIR}\${prefix}/${SSM_PYTHON_DIR}/ssm.py\")
  message(STATUS \"Installing: \${target}\")
  file(WRITE \"\${target}\" \"\${text}\")
")

# Debian package (cpack -G DEB): library, headers, programs, model, Python module.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ssmkit)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "ssmkit developers <ssmkit@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "statistical shape model kernel for surgical planning (C ABI, CLI, device shim)")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# The run-time dependencies are read off the installed binaries by dpkg-shlibdeps.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3, python3-numpy")
# Debug information stays in the build tree; the package carries stripped binaries.
set(CPACK_STRIP_FILES ON)
include(CPack)
