#!/usr/bin/env bash
# Builds the .ssm loader fuzzer (tests/fuzz/model_loader_fuzz.cpp) with clang++ and libFuzzer +
# ASan + UBSan, then runs it briefly over the seed corpus (tests/fuzz/corpus/model).
#
#   tests/fuzz/run_model_fuzz.sh [BUILD_DIR [SECONDS]]    build if stale, then fuzz (default 20 s)
#   tests/fuzz/run_model_fuzz.sh --build-only [BUILD_DIR]  just build (the CMake target does this)
#
# The binary is BUILD_DIR/fuzz/model_loader_fuzz (BUILD_DIR defaults to build/). New inputs go to
# a temporary directory, so the checked-in corpus is never modified; a crash leaves its input in
# BUILD_DIR/fuzz/ (crash-*) and makes the script fail. Without clang++ the script says so and
# exits 0: the project itself builds with g++ and clang is optional (DESIGN.md).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build_only=0
if [[ ${1:-} == --build-only ]]; then
  build_only=1
  shift
fi
build_dir=$(mkdir -p "${1:-$root/build}" && cd "${1:-$root/build}" && pwd)
seconds=${2:-${SSM_FUZZ_SECONDS:-20}}
clang=${CLANGXX:-clang++}

if ! command -v "$clang" >/dev/null 2>&1; then
  echo "run_model_fuzz: $clang not found; the .ssm loader fuzzer is skipped"
  exit 0
fi

out="$build_dir/fuzz"
binary="$out/model_loader_fuzz"
mkdir -p "$out"
sources=(
  "$root/tests/fuzz/model_loader_fuzz.cpp"
  "$root/src/model/model_file.cpp"
  "$root/src/model/shape_model.cpp"
  "$root/src/model/procrustes.cpp"
  "$root/src/core/arena.cpp"
  "$root/src/core/crc32c.cpp"
  "$root/src/core/diagnostics.cpp"
  "$root/src/core/file_io.cpp"
  "$root/src/core/status.cpp"
)
eigen_flags=$(pkg-config --cflags eigen3 2>/dev/null || echo "-isystem /usr/include/eigen3")
eigen_flags=${eigen_flags//-I/-isystem }

stale=0
if [[ ! -x $binary ]]; then
  stale=1
elif [[ -n $(find "${sources[@]}" "$root"/src/model/*.h "$root"/src/core/*.h -newer "$binary" \
              -print -quit) ]]; then
  stale=1
fi
if [[ $stale == 1 ]]; then
  echo "run_model_fuzz: building $binary with $clang"
  # shellcheck disable=SC2086  # eigen_flags is a list of flags
  "$clang" -std=c++20 -O1 -g -fno-omit-frame-pointer -fno-exceptions -fno-rtti \
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -Wall -Wextra -Werror -DEIGEN_MPL2_ONLY -I "$root/src" $eigen_flags \
    "${sources[@]}" -o "$binary.tmp"
  mv "$binary.tmp" "$binary"
fi
if [[ $build_only == 1 ]]; then
  exit 0
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "run_model_fuzz: fuzzing the .ssm loader for $seconds s"
"$binary" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
  -print_final_stats=1 -artifact_prefix="$out/" "$work" "$root/tests/fuzz/corpus/model"
