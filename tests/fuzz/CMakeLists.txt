# The libFuzzer target for the .ssm loader. libFuzzer needs clang (-fsanitize=fuzzer) while the
# project builds with g++, so tests/fuzz/run_model_fuzz.sh compiles it with clang++ directly and
# this file only offers that as a target (not part of ALL):
#   cmake --build build --target ssm-model-fuzz   ->  build/fuzz/model_loader_fuzz
# The short fuzzing run itself is `tests/fuzz/run_model_fuzz.sh build` (called by scripts/test).
find_program(SSM_CLANGXX NAMES clang++ clang++-16 clang++-15 clang++-14)
if(SSM_CLANGXX)
  add_custom_target(ssm-model-fuzz
    COMMAND ${CMAKE_COMMAND} -E env CLANGXX=${SSM_CLANGXX}
            ${CMAKE_CURRENT_SOURCE_DIR}/run_model_fuzz.sh --build-only ${CMAKE_BINARY_DIR}
    COMMENT "Building the .ssm loader fuzzer with ${SSM_CLANGXX}"
    VERBATIM)
else()
  message(STATUS "clang++ not found: the .ssm loader fuzzer (ssm-model-fuzz) is not available")
endif()
