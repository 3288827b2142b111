#!/usr/bin/env python3
"""Fails (exit 1) on an include that points the wrong way between the library's modules.

The rule (docs/architecture.md): core <- {dds, net, plant, safety, hw} <- control <- node <- setup
<- {runner, emulator}; runner -> metrics; metrics -> setup. plant/control/safety/node never include
dds. A module may include itself and anything its ALLOWED entry lists; nothing else. Prints one
line per offending include (file:line: module -> module) and a pass/fail line.
"""
import os
import re
import sys

ALLOWED = {
    "core": set(),
    "dds": {"core"},
    "net": {"core"},
    "plant": {"core"},
    "safety": {"core"},
    "hw": {"core", "plant"},
    "control": {"core", "net", "plant", "safety", "hw"},
    "node": {"core", "net", "plant", "safety", "hw", "control"},
    "setup": {"core", "net", "plant", "safety", "hw", "control", "dds", "node"},
    "metrics": {"core", "net", "plant", "safety", "hw", "control", "dds", "node", "setup"},
    "emulator": {"core", "net", "plant", "safety", "hw", "control", "dds", "node", "setup"},
    "runner": {"core", "net", "plant", "safety", "hw", "control", "dds", "node", "setup", "metrics"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]teleop/([a-z_]+)/')


def module_of(path, root):
    rel = os.path.relpath(path, root).split(os.sep)
    # common/include/teleop/<m>/... or common/src/<m>/...
    if rel[:3] == ["common", "include", "teleop"] and len(rel) > 4:
        return rel[3]
    if rel[:2] == ["common", "src"] and len(rel) > 3:
        return rel[2]
    return None


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    bad = 0
    checked = 0
    for base in ("common/include/teleop", "common/src"):
        for dirpath, _, names in os.walk(os.path.join(root, base)):
            for name in names:
                if not name.endswith((".hpp", ".cpp", ".h")):
                    continue
                path = os.path.join(dirpath, name)
                mod = module_of(path, root)
                if mod is None:
                    continue
                if mod not in ALLOWED:
                    print(f"{os.path.relpath(path, root)}: module '{mod}' is not in the layering table "
                          f"(tests/check_layering.py ALLOWED)")
                    bad += 1
                    continue
                with open(path, encoding="utf-8") as f:
                    for lineno, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        checked += 1
                        dep = m.group(1)
                        if dep != mod and dep not in ALLOWED[mod]:
                            print(f"{os.path.relpath(path, root)}:{lineno}: {mod} -> {dep} points the wrong way "
                                  f"({mod} may include: {', '.join(sorted(ALLOWED[mod])) or 'nothing'})")
                            bad += 1
    print(f"layering: {checked} includes checked, {bad} wrong: {'FAIL' if bad else 'PASS'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
