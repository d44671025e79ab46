#!/usr/bin/env python3
"""The layering of src/ as three sources state it, checked against each other:

  - the code: every `#include "<unit>/..."` in src/<unit>/ (the units it really uses);
  - the build: each unit's DEPS in CMakeLists.txt (ssm_unit), written to build/architecture/units.txt;
  - the design: the unit table of docs/architecture.md (layer, dependencies, in libssm or not).

Fails if they disagree, if a unit depends on a unit at its own layer or above, if libssm.so's
units depend on a unit outside it, if abi/ includes a unit outside libssm, or if firmware-host
includes any unit (it reaches the kernel through the C ABI only).
Usage: check_layers.py SOURCE_DIR UNITS_TXT
"""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([a-z_]+)/[^"]+"', re.M)


def unit_includes(directory, units):
    used = set()
    for root, _, files in os.walk(directory):
        for name in files:
            if name.endswith((".h", ".cpp", ".inc")):
                with open(os.path.join(root, name), encoding="utf-8") as f:
                    used.update(u for u in INCLUDE.findall(f.read()) if u in units)
    return used


def read_cmake_units(path):
    units = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") or ":" not in line:
                continue
            name, deps = line.split(":", 1)
            units[name.strip()] = set(deps.split())
    return units


def read_doc_table(path):
    """Rows of the table under '## Units' : | `unit` | layer | `dep`, `dep` | yes/no | what |."""
    units = {}
    in_section = False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("## "):
                in_section = line.strip() == "## Units"
                continue
            if not in_section or not line.startswith("| `"):
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            name = cells[0].strip("`")
            deps = set(re.findall(r"`([a-z_]+)`", cells[2]))
            units[name] = {"layer": int(cells[1]), "deps": deps, "libssm": cells[3] == "yes"}
    return units


def main():
    source, units_txt = sys.argv[1], sys.argv[2]
    errors = []
    src = os.path.join(source, "src")
    folders = {d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d))}
    cmake = read_cmake_units(units_txt)
    doc = read_doc_table(os.path.join(source, "docs", "architecture.md"))
    if not doc:
        errors.append("docs/architecture.md has no unit table under '## Units'")
    for what, names in (("CMakeLists.txt (ssm_unit)", set(cmake)), ("docs/architecture.md", set(doc))):
        if names != folders:
            errors.append(f"{what} lists {sorted(names)}, src/ has {sorted(folders)}")
    for unit in sorted(folders & set(cmake) & set(doc)):
        code = unit_includes(os.path.join(src, unit), folders) - {unit}
        if code != cmake[unit]:
            errors.append(f"{unit}: the code includes {sorted(code)}, CMake DEPS are "
                          f"{sorted(cmake[unit])}")
        if doc[unit]["deps"] != cmake[unit]:
            errors.append(f"{unit}: docs/architecture.md says it depends on "
                          f"{sorted(doc[unit]['deps'])}, CMake DEPS are {sorted(cmake[unit])}")
        for dep in sorted(code | cmake[unit]):
            if dep in doc and doc[dep]["layer"] >= doc[unit]["layer"]:
                errors.append(f"{unit} (layer {doc[unit]['layer']}) depends on {dep} "
                              f"(layer {doc[dep]['layer']}): only lower layers may be used")
            if doc[unit]["libssm"] and dep in doc and not doc[dep]["libssm"]:
                errors.append(f"{unit} is in libssm.so but depends on {dep}, which is not")
    kernel = {u for u, row in doc.items() if row["libssm"]}
    abi_uses = unit_includes(os.path.join(source, "abi"), folders)
    if abi_uses - kernel:
        errors.append(f"abi/ includes {sorted(abi_uses - kernel)}, not in libssm.so per the table")
    host_uses = unit_includes(os.path.join(source, "firmware-host"), folders)
    if host_uses:
        errors.append(f"firmware-host includes src/ units {sorted(host_uses)}: C ABI only")
    if errors:
        print("architecture check failed:\n  " + "\n  ".join(errors))
        return 1
    print(f"architecture: {len(folders)} units, includes = CMake DEPS = docs/architecture.md, "
          f"layers respected, libssm.so closed over {sorted(kernel)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
