#!/bin/sh
# firmware-host must reach ssmkit only through the C ABI: each binary given links libssm.so.1
# dynamically and contains no C++ symbol of the library's units (namespace ssm::). The one
# namespace allowed is ssm::api: the public header-only wrapper include/ssm/ssm.hpp, which calls
# nothing but the C functions of ssm.h.
set -eu
status=0
for bin in "$@"; do
  if ! ldd "$bin" | grep -q 'libssm\.so\.1'; then
    echo "$bin: does not link libssm.so.1"; status=1
  fi
  if nm -C "$bin" | grep ' ssm::' | grep -qv ' ssm::api::'; then
    echo "$bin: contains symbols of the library's units:"
    nm -C "$bin" | grep ' ssm::' | grep -v ' ssm::api::' | head -5; status=1
  fi
done
[ $status -eq 0 ] && echo "links only the C ABI: $*"
exit $status
