#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (one per parser; list and sources in fuzz.mk) with
# clang++ and -fsanitize=fuzzer,address,undefined, then runs each for a bounded time over its
# committed seed corpus (tests/fuzz/corpus/<target>, dictionary tests/fuzz/dict/<target>.dict if
# there is one).
#
#   tests/fuzz/run_fuzz.sh [BUILD_DIR [SECONDS_PER_TARGET [TARGET...]]]   build if stale, fuzz
#   tests/fuzz/run_fuzz.sh --build-only [BUILD_DIR [TARGET...]]          just build (CMake does)
#
# BUILD_DIR defaults to build/, SECONDS_PER_TARGET to $SSM_FUZZ_SECONDS or 12; the binaries are
# BUILD_DIR/fuzz/<target>_fuzz, the objects (shared between targets, rebuilt only when their
# source or a header changed) BUILD_DIR/fuzz/obj. New inputs go to a temporary directory, so the
# checked-in corpora are never modified. Any crash, sanitizer report, leak, timeout or broken
# invariant fails the script and leaves its input as BUILD_DIR/fuzz/<target>-crash-* (etc.);
# the log is BUILD_DIR/fuzz/<target>.log. At the end it prints each target's executions
# (libFuzzer's stat::number_of_executed_units) and the total. Without clang++ the script says so
# and exits 0: the project itself builds with g++ and clang is optional (DESIGN.md).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build_only=0
if [[ ${1:-} == --build-only ]]; then
  build_only=1
  shift
fi
build_dir=$(mkdir -p "${1:-$root/build}" && cd "${1:-$root/build}" && pwd)
shift || true
seconds=${SSM_FUZZ_SECONDS:-12}
if [[ $build_only == 0 && $# -gt 0 ]]; then
  seconds=$1
  shift
fi
clang=${CLANGXX:-clang++}

if ! command -v "$clang" >/dev/null 2>&1; then
  echo "run_fuzz: $clang not found; the fuzz targets are skipped"
  exit 0
fi

out="$build_dir/fuzz"
mkdir -p "$out"
mk="$root/tests/fuzz/fuzz.mk"
all_targets=$(make -s -f "$mk" ROOT="$root" OUT="$out" list)
targets=("$@")
if [[ ${#targets[@]} == 0 ]]; then
  read -r -a targets <<<"$all_targets"
fi
for t in "${targets[@]}"; do
  if [[ " $all_targets " != *" $t "* ]]; then
    echo "run_fuzz: unknown target '$t' (targets: $all_targets)" >&2
    exit 2
  fi
done

compiler=$clang
if [[ -z ${SSM_FUZZ_NO_CCACHE:-} ]] && command -v ccache >/dev/null 2>&1; then
  compiler="ccache $clang"
fi
eigen_flags=$(pkg-config --cflags eigen3 2>/dev/null || echo "-isystem /usr/include/eigen3")
eigen_flags=${eigen_flags//-I/-isystem }
build_start=$(date +%s)
if ! make -q -f "$mk" ROOT="$root" OUT="$out" CXX="$compiler" EIGEN_FLAGS="$eigen_flags" \
       TARGETS="${targets[*]}" 2>/dev/null; then
  echo "run_fuzz: building ${#targets[@]} fuzz targets with $clang in $out"
  make -f "$mk" -j "${SSM_JOBS:-$(nproc)}" ROOT="$root" OUT="$out" CXX="$compiler" \
    EIGEN_FLAGS="$eigen_flags" TARGETS="${targets[*]}"
  echo "run_fuzz: built in $(( $(date +%s) - build_start )) s"
fi
if [[ $build_only == 1 ]]; then
  exit 0
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "run_fuzz: ${#targets[@]} targets, $seconds s each"
total=0
failed=()
summary=()
for t in "${targets[@]}"; do
  corpus="$root/tests/fuzz/corpus/$t"
  args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384
        -print_final_stats=1 -artifact_prefix="$out/$t-")
  if [[ -f $root/tests/fuzz/dict/$t.dict ]]; then
    args+=(-dict="$root/tests/fuzz/dict/$t.dict")
  fi
  mkdir -p "$work/$t"
  seeds=()
  if [[ -d $corpus ]]; then
    seeds=("$corpus")
  fi
  status=0
  "$out/${t}_fuzz" "${args[@]}" "$work/$t" "${seeds[@]}" >"$out/$t.log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$out/$t.log" | tail -1)
  runs=${runs:-0}
  total=$(( total + runs ))
  if [[ $status != 0 ]]; then
    failed+=("$t")
    summary+=("$(printf '  %-16s %10s executions  FAILED (exit %s, log %s)' "$t" "$runs" "$status" "$out/$t.log")")
    echo "run_fuzz: $t FAILED; the end of its log:" >&2
    tail -n 40 "$out/$t.log" >&2
  else
    summary+=("$(printf '  %-16s %10s executions' "$t" "$runs")")
    echo "run_fuzz: $t: $runs executions"
  fi
done
echo "run_fuzz: executions per target ($seconds s each):"
printf '%s\n' "${summary[@]}"
printf '  %-16s %10s executions\n' "total" "$total"
if [[ ${#failed[@]} != 0 ]]; then
  echo "run_fuzz: ${#failed[@]} target(s) failed: ${failed[*]}" >&2
  exit 1
fi
echo "run_fuzz: no crashes"
