cmake_minimum_required(VERSION 3.25)
project(ssmkit VERSION 0.1.0 LANGUAGES C CXX)

# ---------------------------------------------------------------------------
# Global settings. Layout and rules: ../shared/DESIGN.md (copied in README.md).
# ---------------------------------------------------------------------------
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(SSM_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SSM_BUILD_BENCH "Build the Google Benchmark program ssm-bench" ON)

set(SSM_WARNINGS -Wall -Wextra -Wpedantic -Werror)
# The kernel rule: no exceptions, no RTTI in src/ and abi/ (DESIGN.md). OpenMesh's own headers
# need both, so translation units whose file name contains "openmesh" are the one exception.
set(SSM_KERNEL_FLAGS -fno-exceptions -fno-rtti)
set(SSM_OPENMESH_FLAGS -fexceptions -frtti)

if(SSM_SANITIZE)
  # -O1 -g1: about half the compile time of -O2 -g on this Eigen-heavy code, stacks still named.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                      -O1 -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------------------
# Dependencies: Debian 12 packages only (scripts/setup installs them).
# ---------------------------------------------------------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(embree 3.13 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
# MUMPS, sequential build (libmumps-seq-5.5 + libmumps-headers-dev; not libmumps-seq-dev, which
# pulls in the MPI build and Open MPI): the direct solver of large mean-value systems
# (src/param/multifrontal_lu.h). Only the modelling code calls it; libssm.so links as needed.
find_path(MUMPS_INCLUDE_DIR dmumps_c.h REQUIRED)
find_library(MUMPS_DMUMPS_LIBRARY NAMES dmumps_seq-5.5 dmumps_seq REQUIRED)
# HDF5's C library (libhdf5-dev, serial build): Statismo / Scalismo .h5 models (src/statismo).
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)

# ---------------------------------------------------------------------------
# ssm_core: the C++ library (all of src/), static and position independent so that it can be
# linked into libssm.so, the CLI and the tests. One folder per unit; new files are picked up.
# ---------------------------------------------------------------------------
file(GLOB SSM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.cpp)
add_library(ssm_core STATIC ${SSM_CORE_SOURCES})
target_include_directories(ssm_core PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/include)
target_compile_options(ssm_core PRIVATE ${SSM_WARNINGS})
foreach(src IN LISTS SSM_CORE_SOURCES)
  get_filename_component(name ${src} NAME)
  if(name MATCHES "openmesh")
    set_source_files_properties(${src} TARGET_DIRECTORY ssm_core PROPERTIES COMPILE_OPTIONS "${SSM_OPENMESH_FLAGS}")
  else()
    set_source_files_properties(${src} TARGET_DIRECTORY ssm_core PROPERTIES COMPILE_OPTIONS "${SSM_KERNEL_FLAGS}")
  endif()
endforeach()
target_compile_definitions(ssm_core PUBLIC EIGEN_MPL2_ONLY
  SSM_VERSION_STRING_FROM_BUILD="${PROJECT_VERSION}")
target_include_directories(ssm_core SYSTEM PRIVATE ${MUMPS_INCLUDE_DIR})
target_link_libraries(ssm_core PUBLIC Eigen3::Eigen embree TBB::tbb OpenMeshCore Threads::Threads
                      PkgConfig::HDF5 PRIVATE ${MUMPS_DMUMPS_LIBRARY})

# ---------------------------------------------------------------------------
# libssm.so: the flat C ABI. Exports only ssm_* (abi/libssm.map); SONAME libssm.so.1.
# ---------------------------------------------------------------------------
file(GLOB SSM_ABI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/abi/*.cpp)
add_library(ssm SHARED ${SSM_ABI_SOURCES})
target_compile_options(ssm PRIVATE ${SSM_WARNINGS} ${SSM_KERNEL_FLAGS} -fvisibility=hidden)
target_include_directories(ssm PUBLIC ${CMAKE_SOURCE_DIR}/include PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(ssm PRIVATE ssm_core)
set_target_properties(ssm PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 1
  LINK_DEPENDS ${CMAKE_SOURCE_DIR}/abi/libssm.map)
target_link_options(ssm PRIVATE -Wl,--version-script=${CMAKE_SOURCE_DIR}/abi/libssm.map
  -Wl,--no-undefined -Wl,--exclude-libs,ALL -Wl,--as-needed)

# ---------------------------------------------------------------------------
# The ssmkit command-line program (tools/ssmkit).
# ---------------------------------------------------------------------------
file(GLOB SSMKIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/ssmkit/*.cpp)
add_executable(ssmkit ${SSMKIT_SOURCES})
target_compile_options(ssmkit PRIVATE ${SSM_WARNINGS})
# tools/common: header-only number parser and input-file opener, shared with firmware-host.
target_include_directories(ssmkit PRIVATE ${CMAKE_SOURCE_DIR}/tools)
# cairo draws the PNG plots and pictures of the reports (a tools-only dependency; the kernel
# and libssm.so never link it).
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
target_link_libraries(ssmkit PRIVATE ssm_core ssm PkgConfig::CAIRO)
# The model `ssmkit template` uses when no --model is given.
target_compile_definitions(ssmkit PRIVATE
  SSM_DEFAULT_MODEL_PATH="${CMAKE_SOURCE_DIR}/data/models/infant-neurocranium.ssm"
  SSM_DEFAULT_COMPLEX_PATH="${CMAKE_SOURCE_DIR}/data/complexes/infant-neurocranium.json")

# ---------------------------------------------------------------------------
# Tests: one GoogleTest program over tests/<unit>/*_test.cpp, a C99 ABI test, Python tests.
# ---------------------------------------------------------------------------
enable_testing()
find_package(GTest REQUIRED)

add_library(ssm_test_support STATIC ${CMAKE_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_include_directories(ssm_test_support PUBLIC ${CMAKE_SOURCE_DIR}/tests)
target_compile_options(ssm_test_support PRIVATE ${SSM_WARNINGS})

file(GLOB SSM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*/*_test.cpp)
add_executable(ssm-tests ${SSM_TEST_SOURCES})
target_compile_options(ssm-tests PRIVATE ${SSM_WARNINGS})
target_include_directories(ssm-tests PRIVATE ${CMAKE_SOURCE_DIR}/tools)
target_compile_definitions(ssm-tests PRIVATE
  SSM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" SSM_BINARY_DIR="${CMAKE_BINARY_DIR}")
target_link_libraries(ssm-tests PRIVATE ssm_core ssm ssm_test_support GTest::gtest GTest::gtest_main)
set_target_properties(ssm-tests PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(ssm-tests ssmkit ssm)
# CGAL's exact Surface_mesh_shortest_path is the oracle of the geodesic tests (header-only +
# gmp/mpfr from libcgal-dev; test and bench only, never linked into the library).
find_package(CGAL REQUIRED)
target_link_libraries(ssm-tests PRIVATE CGAL::CGAL)
include(GoogleTest)
gtest_discover_tests(ssm-tests WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
if(NOT SSM_SANITIZE)
  # Issue 5's acceptance run: 1,000 random pairs per mesh against CGAL's exact paths (the
  # discovered tests above use 100; ~1.5 min here, too slow to repeat under the sanitizers).
  add_test(NAME geodesic.cgal_oracle_1000_pairs
    COMMAND ssm-tests --gtest_filter=GeodesicOracle.*
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(geodesic.cgal_oracle_1000_pairs PROPERTIES ENVIRONMENT SSM_GEODESIC_PAIRS=1000)
endif()

# The public header must be clean C99 (DESIGN.md): compile a C program against it, pedantic.
add_executable(ssm-abi-c-test ${CMAKE_SOURCE_DIR}/tests/abi/abi_c_test.c)
target_compile_options(ssm-abi-c-test PRIVATE -std=c99 -pedantic -Wall -Wextra -Werror)
target_link_libraries(ssm-abi-c-test PRIVATE ssm)
set_target_properties(ssm-abi-c-test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME abi.c99_program COMMAND ssm-abi-c-test)

# The allocation-failure sweep (tests/abi/alloc_failure_sweep.cpp) links the C ABI statically:
# the injection counter it arms (core/arena.h) is then the one the ABI's allocations ask.
add_library(ssm_abi_static STATIC ${SSM_ABI_SOURCES})
target_compile_options(ssm_abi_static PRIVATE ${SSM_WARNINGS} ${SSM_KERNEL_FLAGS})
target_include_directories(ssm_abi_static PUBLIC ${CMAKE_SOURCE_DIR}/include
  PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(ssm_abi_static PUBLIC ssm_core)
add_executable(ssm-alloc-failure-tests ${CMAKE_SOURCE_DIR}/tests/abi/alloc_failure_sweep.cpp)
target_compile_options(ssm-alloc-failure-tests PRIVATE ${SSM_WARNINGS})
# Not ssm_test_support: its malloc interposer would hide the allocations from a leak checker.
target_include_directories(ssm-alloc-failure-tests PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(ssm-alloc-failure-tests PRIVATE ssm_abi_static ssm_core
  GTest::gtest GTest::gtest_main)
set_target_properties(ssm-alloc-failure-tests PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
gtest_discover_tests(ssm-alloc-failure-tests WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
  DISCOVERY_TIMEOUT 60)

add_test(NAME abi.exports_only_ssm
  COMMAND ${CMAKE_SOURCE_DIR}/tests/abi/check_exports.sh $<TARGET_FILE:ssm>)
add_test(NAME abi.kernel_compile_flags
  COMMAND ${CMAKE_SOURCE_DIR}/tests/abi/check_compile_flags.py ${CMAKE_BINARY_DIR}/compile_commands.json)

find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME abi.python
  COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${CMAKE_SOURCE_DIR}/tests/abi -p "test_*.py" -v)
set(SSM_PYTHON_ENV "SSM_LIBRARY=$<TARGET_FILE:ssm>;PYTHONPATH=${CMAKE_SOURCE_DIR}/abi/python")
if(SSM_SANITIZE)
  # An uninstrumented interpreter loading a sanitized libssm.so needs the ASan runtime first;
  # the interpreter's own never-freed objects are not ours, so leak checking is off here only.
  # libstdc++ is preloaded too: ASan resolves the real __cxa_throw when it starts, and Embree
  # throws (and catches) internally, e.g. when the memory budget refuses an allocation.
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                  OUTPUT_VARIABLE SSM_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6
                  OUTPUT_VARIABLE SSM_LIBSTDCXX OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND SSM_PYTHON_ENV "LD_PRELOAD=${SSM_ASAN_RUNTIME}:${SSM_LIBSTDCXX}"
       "ASAN_OPTIONS=detect_leaks=0")
endif()
set_tests_properties(abi.python PROPERTIES ENVIRONMENT "${SSM_PYTHON_ENV}")

# The .ssm loader fuzzer (clang + libFuzzer; run briefly by scripts/test).
add_subdirectory(tests/fuzz)

# Device software over the C ABI only: ssm_host_lib, build/bin/ssm-host, build/tests/ssm-host-tests.
add_subdirectory(firmware-host)

# ---------------------------------------------------------------------------
# Benchmarks (Google Benchmark): build/bin/ssm-bench, names <unit>/<what>/<impl>.
# ---------------------------------------------------------------------------
if(SSM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB SSM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
  add_executable(ssm-bench ${SSM_BENCH_SOURCES})
  target_compile_options(ssm-bench PRIVATE ${SSM_WARNINGS})
  target_include_directories(ssm-bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(ssm-bench PRIVATE SSM_BINARY_DIR="${CMAKE_BINARY_DIR}"
                             SSM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # CGAL is the side-by-side peer of the query benchmarks only (header-only, libcgal-dev).
  find_package(CGAL REQUIRED)
  # ssm: the C ABI rows (fit/surface_cloud50k/abi_*) call the shared library as users do.
  target_link_libraries(ssm-bench PRIVATE ssm_core ssm CGAL::CGAL benchmark::benchmark
                        benchmark::benchmark_main)
endif()
