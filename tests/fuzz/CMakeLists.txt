# The libFuzzer targets (one per parser, tests/fuzz/fuzz.mk). libFuzzer needs clang
# (-fsanitize=fuzzer) while the project builds with g++, so tests/fuzz/run_fuzz.sh compiles them
# with clang++ directly and this file only offers that as targets (not part of ALL):
#   cmake --build build --target ssm-fuzz         ->  build/fuzz/<target>_fuzz, every target
#   cmake --build build --target ssm-model-fuzz   ->  build/fuzz/model_fuzz only
# The bounded fuzzing run itself is `tests/fuzz/run_fuzz.sh build` (called by scripts/test).
find_program(SSM_CLANGXX NAMES clang++ clang++-16 clang++-15 clang++-14)
if(SSM_CLANGXX)
  add_custom_target(ssm-fuzz
    COMMAND ${CMAKE_COMMAND} -E env CLANGXX=${SSM_CLANGXX}
            ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh --build-only ${CMAKE_BINARY_DIR}
    COMMENT "Building the fuzz targets with ${SSM_CLANGXX}"
    VERBATIM)
  add_custom_target(ssm-model-fuzz
    COMMAND ${CMAKE_COMMAND} -E env CLANGXX=${SSM_CLANGXX}
            ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh --build-only ${CMAKE_BINARY_DIR} model
    COMMENT "Building the .ssm loader fuzzer with ${SSM_CLANGXX}"
    VERBATIM)
else()
  message(STATUS "clang++ not found: the fuzz targets (ssm-fuzz, ssm-model-fuzz) are not available")
endif()
