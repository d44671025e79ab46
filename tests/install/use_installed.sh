#!/usr/bin/env bash
# Part of install_test.sh, run with the source and build trees hidden: uses an installed prefix
# as a user would. Usage: use_installed.sh PREFIX C_CONSUMER CMAKE_CONSUMER
set -euo pipefail
prefix=$1
fail() { echo "install test (installed copy): $*" >&2; exit 1; }
out=$(mktemp -d /tmp/ssmkit-use.XXXXXX)
trap 'rm -rf "$out"' EXIT
model="$prefix/share/ssmkit/models/infant-neurocranium.ssm"

# C, built with pkg-config (no RUNPATH: the loader is told where the prefix's library is).
line=$(LD_LIBRARY_PATH="$prefix/lib" "$2" "$model") || fail "the pkg-config consumer failed"
case "$line" in "vertices 8209 "*) ;; *) fail "pkg-config consumer printed '$line'";; esac
# C++/CMake, built with find_package(ssmkit): CMake's build RUNPATH names the prefix.
line=$("$3" "$model") || fail "the find_package consumer failed"
case "$line" in "vertices 8209 "*) ;; *) fail "find_package consumer printed '$line'";; esac

# ssmkit with its default model, found relative to itself.
"$prefix/bin/ssmkit" template --width 95 --length 114 --height 111 --out "$out/t.stl" \
  --report "$out/t.json" >/dev/null || fail "ssmkit template failed"
grep -q "\"$model\"" "$out/t.json" || fail "the report does not name the installed model"
triangles=$(od -An -tu4 -j80 -N4 "$out/t.stl" | tr -d ' ')
[ "$(stat -c %s "$out/t.stl")" = $((84 + 50 * triangles)) ] || fail "t.stl is not a binary STL"
# Without its share/ folder the program says what it searched, and writes nothing.
mkdir -p "$out/bare/bin" "$out/bare/lib" "$out/empty"
cp "$prefix/bin/ssmkit" "$out/bare/bin/"
cp -P "$prefix"/lib/libssm.so* "$out/bare/lib/"
if SSM_MODEL_PATH="$out/empty" "$out/bare/bin/ssmkit" template --width 95 --length 114 \
     --height 111 --out "$out/u.stl" 2>"$out/err" >/dev/null; then
  fail "ssmkit template without a default model succeeded"
fi
grep -q "was not found (searched $out/empty/infant-neurocranium.ssm, $out/bare/bin/../share" \
  "$out/err" || fail "the missing-model message does not list the search path: $(cat "$out/err")"
[ ! -e "$out/u.stl" ] || fail "a template was written without a model"
# An explicit search path wins over the prefix.
mkdir "$out/models"
cp "$model" "$out/models/"
SSM_MODEL_PATH="$out/models" "$prefix/bin/ssmkit" template --width 95 --length 114 \
  --height 111 --out "$out/v.stl" --report "$out/v.json" >/dev/null || fail "SSM_MODEL_PATH run"
grep -q "\"$out/models/infant-neurocranium.ssm\"" "$out/v.json" ||
  fail "SSM_MODEL_PATH did not take precedence over the prefix"

# ssm-host, typed readings, template from its default model.
printf '121.0\n121.4\n148\n148.2\n112\n112.3\n' >"$out/script.txt"
"$prefix/bin/ssm-host" --script "$out/script.txt" --out "$out/m.json" \
  --template-out "$out/h.stl" --audit "$out/a.jsonl" >/dev/null 2>&1 || fail "ssm-host failed"
[ -s "$out/h.stl" ] || fail "ssm-host wrote no template"
grep -q "\"model\": \"$model\"" "$out/m.json" || fail "ssm-host did not use the installed model"

# Python: the installed module finds the installed library by itself.
PYTHONPATH="$prefix/lib/python3/dist-packages" /usr/bin/python3 - "$model" <<'PY' ||
import sys
import ssm
with open(sys.argv[1], "rb") as f:
    data = f.read()
with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as context:
    with ssm.Model(context, data) as model:
        assert model.point_count == 8209, model.point_count
PY
  fail "the installed Python module failed"
