#!/bin/sh
# firmware-host must reach ssmkit only through the C ABI: each binary given links libssm.so.1
# dynamically and contains no C++ symbol of ssm_core (namespace ssm::).
set -eu
status=0
for bin in "$@"; do
  if ! ldd "$bin" | grep -q 'libssm\.so\.1'; then
    echo "$bin: does not link libssm.so.1"; status=1
  fi
  if nm -C "$bin" | grep -q ' ssm::'; then
    echo "$bin: contains ssm_core symbols:"; nm -C "$bin" | grep ' ssm::' | head -5; status=1
  fi
done
[ $status -eq 0 ] && echo "links only the C ABI: $*"
exit $status
