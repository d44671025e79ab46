#!/usr/bin/env python3
"""The kernel rule of DESIGN.md, checked on the real compile commands: every translation unit
under src/ and abi/ is compiled with -fno-exceptions -fno-rtti and warnings as errors, except
files whose name contains "openmesh" (OpenMesh's headers need exceptions and RTTI); no other file
includes an OpenMesh header; no exception keywords outside those files."""
import json
import os
import re
import sys

commands = json.load(open(sys.argv[1]))
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
problems = []
seen = 0
for entry in commands:
    path = os.path.relpath(entry["file"], root)
    if not (path.startswith("src/") or path.startswith("abi/")):
        continue
    seen += 1
    args = entry.get("command") or " ".join(entry["arguments"])
    for flag in ("-Wall", "-Wextra", "-Wpedantic", "-Werror"):
        if flag not in args.split():
            problems.append(f"{path}: missing {flag}")
    if "openmesh" in os.path.basename(path):
        continue
    flags = args.split()
    # The last of -f(no-)exceptions wins, as in the compiler.
    exceptions = [f for f in flags if f in ("-fexceptions", "-fno-exceptions")]
    rtti = [f for f in flags if f in ("-frtti", "-fno-rtti")]
    if not exceptions or exceptions[-1] != "-fno-exceptions":
        problems.append(f"{path}: not compiled with -fno-exceptions")
    if not rtti or rtti[-1] != "-fno-rtti":
        problems.append(f"{path}: not compiled with -fno-rtti")

keyword = re.compile(r"^\s*[^/]*\b(throw|try|catch)\b")
for top in ("src", "abi"):
    for directory, _, files in os.walk(os.path.join(root, top)):
        for name in files:
            if not name.endswith((".h", ".hpp", ".cpp")) or "openmesh" in name:
                continue
            path = os.path.join(directory, name)
            for number, line in enumerate(open(path, encoding="utf-8"), 1):
                code = line.split("//")[0]
                if "OpenMesh/" in code and "#include" in code:
                    problems.append(f"{os.path.relpath(path, root)}:{number}: OpenMesh header outside an openmesh file")
                if keyword.search(code) and not code.strip().startswith("*"):
                    problems.append(f"{os.path.relpath(path, root)}:{number}: exception keyword")

if seen == 0:
    problems.append("no src/ or abi/ translation units in compile_commands.json")
for p in problems:
    print(p)
print(f"checked {seen} translation units: {'FAIL' if problems else 'ok'}")
sys.exit(1 if problems else 0)
