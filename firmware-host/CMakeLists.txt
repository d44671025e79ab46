# firmware-host: the device shim. It links ONLY against libssm (the C ABI, include/ssm/ssm.h) and
# hidapi / libusb - never against ssm_core - to prove the ABI is enough for device software.
# Exception-free and RTTI-free like the kernel: this is device software.

file(GLOB SSM_HOST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ssm_host_lib STATIC ${SSM_HOST_SOURCES})
# tools/common: the header-only number parser and input-file opener shared with ssmkit.
target_include_directories(ssm_host_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/tools)
target_compile_options(ssm_host_lib PRIVATE ${SSM_WARNINGS} ${SSM_KERNEL_FLAGS})
target_link_libraries(ssm_host_lib PUBLIC ssm PkgConfig::HIDAPI PkgConfig::LIBUSB)
# The model used when no --model is given is found at run time, as for ssmkit
# (tools/common/data_search.h): share/ssmkit/models next to the program's directory.

add_executable(ssm-host ${CMAKE_CURRENT_SOURCE_DIR}/app/ssm_host_main.cpp)
target_compile_options(ssm-host PRIVATE ${SSM_WARNINGS} ${SSM_KERNEL_FLAGS})
target_link_libraries(ssm-host PRIVATE ssm_host_lib)
set_target_properties(ssm-host PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")


# Tests: pure decoders / protocol / session logic run directly; the tests named Umockdev* drive
# the real libhidapi-hidraw and libusb-1.0 against emulated devices and must run under umockdev's
# preload library (umockdev-wrapper; under ASan the wrapper refuses, so preload by hand).
pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
# Python loads libssm.so in the template checks; a sanitized libssm needs the ASan runtime first
# in an uninstrumented interpreter (as for abi.python).
set(SSM_HOST_PYTHON_ENV "")
if(SSM_SANITIZE)
  set(SSM_HOST_PYTHON_ENV "LD_PRELOAD=${SSM_ASAN_RUNTIME}:${SSM_LIBSTDCXX} ASAN_OPTIONS=detect_leaks=0 ")
endif()
file(GLOB SSM_HOST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
add_executable(ssm-host-tests ${SSM_HOST_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/tests/umockdev_support.cpp)
# No RTTI here either: the library's polymorphic classes carry no typeinfo, and UBSan's vptr
# check in a test compiled with RTTI would ask for it.
target_compile_options(ssm-host-tests PRIVATE ${SSM_WARNINGS} -fno-rtti)
target_compile_definitions(ssm-host-tests PRIVATE
  SSM_HOST_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/tests/data" SSM_HOST_BIN="$<TARGET_FILE:ssm-host>"
  SSM_HOST_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests" SSM_HOST_LIBSSM="$<TARGET_FILE:ssm>"
  SSM_HOST_PYTHON="${SSM_HOST_PYTHON_ENV}${Python3_EXECUTABLE}" SSM_HOST_SSMKIT="$<TARGET_FILE:ssmkit>")
target_link_libraries(ssm-host-tests PRIVATE ssm_host_lib PkgConfig::UMOCKDEV GTest::gtest
                      GTest::gtest_main)
set_target_properties(ssm-host-tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
# ssmkit is only run by the tests, as the reference for byte-identical template files.
add_dependencies(ssm-host-tests ssm-host ssmkit)

add_test(NAME host.unit COMMAND ssm-host-tests --gtest_filter=-Umockdev*)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)
if(SSM_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE SSM_HOST_ASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
  add_test(NAME host.umockdev COMMAND ssm-host-tests --gtest_filter=Umockdev*)
  set_tests_properties(host.umockdev PROPERTIES ENVIRONMENT
    "LD_PRELOAD=${SSM_HOST_ASAN}:libumockdev-preload.so.0;ASAN_OPTIONS=detect_leaks=0")
else()
  add_test(NAME host.umockdev COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:ssm-host-tests>
           --gtest_filter=Umockdev*)
endif()
set_tests_properties(host.unit host.umockdev PROPERTIES TIMEOUT 120)

add_test(NAME host.links_only_c_abi
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_links_only_abi.sh $<TARGET_FILE:ssm-host>
          $<TARGET_FILE:ssm-host-tests>)
