#!/usr/bin/env bash
# libssm.so must export the C API only: every defined dynamic symbol starts with ssm_, and the
# SONAME carries the ABI major version.
set -euo pipefail
lib="$1"
symbols=$(nm -D --defined-only "$lib" | awk '{print $3}' | sed 's/@.*//' | grep -v '^LIBSSM_1$' | sort -u)
count=$(printf '%s\n' "$symbols" | grep -c . || true)
bad=$(printf '%s\n' "$symbols" | grep -v '^ssm_' || true)
if [ -n "$bad" ]; then
  echo "libssm.so exports symbols outside ssm_*:"; printf '  %s\n' $bad; exit 1
fi
[ "$count" -gt 0 ] || { echo "libssm.so exports nothing"; exit 1; }
soname=$(objdump -p "$lib" | awk '/SONAME/ {print $2}')
[ "$soname" = "libssm.so.1" ] || { echo "SONAME is '$soname', expected libssm.so.1"; exit 1; }
# Every exported function must be declared in the public header.
header="$(dirname "$0")/../../include/ssm/ssm.h"
for s in $symbols; do
  grep -q "\b$s(" "$header" || { echo "exported $s is not declared in ssm.h"; exit 1; }
done

# The embedded library stays free of the modelling code's solver stack (MUMPS, Fortran, BLAS).
if objdump -p "$lib" | awk '/NEEDED/ {print $2}' | grep -E 'mumps|gfortran|blas|lapack|scotch'; then
  echo "libssm.so depends on the modelling solver stack above"; exit 1
fi
echo "libssm.so: $count symbols, all ssm_*, SONAME $soname, no solver stack"
