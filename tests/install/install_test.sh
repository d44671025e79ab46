#!/usr/bin/env bash
# Installs a built tree into a temporary prefix and uses it as a user would, with the source and
# build trees hidden (a private mount namespace with empty tmpfs over both): a C program built
# with pkg-config, a CMake project using find_package(ssmkit), `ssmkit template`, `ssm-host
# --script` and the Python binding, all from the prefix; the prefix moved elsewhere and used
# again (nothing absolute is baked in but the Python module's library path); then the Debian
# package made by CPack is installed with dpkg, used from /usr, and removed.
# Usage: tests/install/install_test.sh BUILD_DIR    (run as root: mounts and dpkg)
set -euo pipefail
build=$(realpath "$1")
source_dir=$(realpath "$(dirname "$0")/../..")
here="$source_dir/tests/install"
work=$(mktemp -d /tmp/ssmkit-install.XXXXXX)
deb_installed=0
cleanup() {
  if [ "$deb_installed" = 1 ]; then dpkg -r ssmkit >/dev/null 2>&1 || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "install test: $*" >&2; exit 1; }

prefix="$work/prefix"
cmake --install "$build" --prefix "$prefix" >"$work/install.log"
for f in lib/libssm.so.1 lib/libssm.so include/ssm/ssm.h include/ssm/ssm.hpp bin/ssmkit \
         bin/ssm-host share/ssmkit/models/infant-neurocranium.ssm \
         share/ssmkit/complexes/infant-neurocranium.json lib/pkgconfig/ssmkit.pc \
         lib/cmake/ssmkit/ssmkitConfig.cmake lib/cmake/ssmkit/ssmkitTargets.cmake \
         lib/python3/dist-packages/ssm.py; do
  [ -e "$prefix/$f" ] || fail "cmake --install did not install $f"
done
cmp -s "$prefix/share/ssmkit/models/infant-neurocranium.ssm" \
  "$source_dir/data/models/infant-neurocranium.ssm" || fail "installed model differs"
for program in ssmkit ssm-host; do
  runpath=$(readelf -d "$prefix/bin/$program" | sed -n 's/.*(RUNPATH).*\[\(.*\)\]/\1/p')
  [ "$runpath" = '$ORIGIN/../lib' ] || fail "$program RUNPATH is '$runpath', not \$ORIGIN/../lib"
done
grep -q "$build" "$prefix/lib/pkgconfig/ssmkit.pc" && fail "ssmkit.pc names the build tree"

# The consumers are built before the trees are hidden (the compiler needs nothing from them,
# only the prefix; the hidden run below proves it).
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
[ "$(pkg-config --modversion ssmkit)" = "$(sed -n 's/^project(ssmkit VERSION \([0-9.]*\).*/\1/p' \
  "$source_dir/CMakeLists.txt")" ] || fail "pkg-config --modversion ssmkit is wrong"
mkdir "$work/c"
cp "$here/consumer.c" "$work/c/"
# shellcheck disable=SC2046
cc -std=c99 -Wall -Wextra -pedantic -Werror "$work/c/consumer.c" -o "$work/c/consumer" \
  $(pkg-config --cflags --libs ssmkit)
mkdir "$work/cmake"
cp "$here/consumer.c" "$here/consumer_cmake.txt" "$work/cmake/"
mv "$work/cmake/consumer_cmake.txt" "$work/cmake/CMakeLists.txt"
cmake -S "$work/cmake" -B "$work/cmake/build" -DCMAKE_PREFIX_PATH="$prefix" >"$work/cmake.log" ||
  { cat "$work/cmake.log" >&2; fail "find_package(ssmkit) project did not configure"; }
cmake --build "$work/cmake/build" >>"$work/cmake.log" ||
  { cat "$work/cmake.log" >&2; fail "find_package(ssmkit) project did not build"; }
cp "$here/use_installed.sh" "$work/"

# Everything below runs with the source and build trees replaced by empty directories.
# The build tree first: it is often inside the source tree, which then hides it anyway.
hidden() {
  unshare --mount --fork -- bash -c \
    'mount -t tmpfs none "$1" && mount -t tmpfs none "$2" && shift 2 && exec "$@"' \
    hide "$build" "$source_dir" "$@"
}
unset SSM_MODEL_PATH SSM_LIBRARY PYTHONPATH
hidden bash "$work/use_installed.sh" "$prefix" "$work/c/consumer" "$work/cmake/build/consumer" ||
  fail "the installed copy failed with the source and build trees hidden"

# Moved: the programs, the library and the data still find each other.
mv "$prefix" "$work/moved"
hidden "$work/moved/bin/ssmkit" template --width 95 --length 114 --height 111 \
  --out "$work/moved.stl" >/dev/null || fail "ssmkit template from a moved prefix failed"
[ -s "$work/moved.stl" ] || fail "no template from the moved prefix"

# The Debian package, installed for real, used from /usr, removed.
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/deb" >"$work/cpack.log") ||
  { cat "$work/cpack.log" >&2; fail "cpack -G DEB failed"; }
deb=$(ls "$work"/deb/ssmkit_*.deb)
dpkg-deb --field "$deb" Depends | grep -q libembree || fail "the .deb does not depend on Embree"
dpkg -i "$deb" >"$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log" >&2; fail "dpkg -i failed"; }
deb_installed=1
hidden /usr/bin/ssmkit template --width 95 --length 114 --height 111 --out "$work/deb.stl" \
  >/dev/null || fail "/usr/bin/ssmkit template from the package failed"
[ -s "$work/deb.stl" ] || fail "no template from the package"
hidden /usr/bin/python3 -c "import ssm; print(ssm.version_string())" >/dev/null ||
  fail "the packaged Python module does not load"
dpkg -r ssmkit >/dev/null 2>&1 || fail "dpkg -r ssmkit failed"
deb_installed=0
[ ! -e /usr/bin/ssmkit ] || fail "dpkg -r left /usr/bin/ssmkit"
echo "install test: prefix, pkg-config and CMake consumers, ssmkit, ssm-host, Python, moved" \
  "prefix and .deb all passed"
