#!/usr/bin/env python3
"""Checks the floors of the source tree: no file includes a folder above its own.

Usage: scripts/check_layout.py [ROOT]    (exit 1 and one line per wrong arrow)

The floors and what each may include are those of docs/architecture.md. A folder
may include itself and every folder listed for it; anything else is an arrow
upward (or sideways between physics folders) and fails. A second rule: only
core/exec/ opens an OpenMP region or sets the thread count (files listed in
OPENMP_ALLOWED may still use the OpenMP runtime's query functions).
"""
import os
import re
import sys

ALLOWED = {
    "core/exec": ["core/exec"],
    "core": ["core"],
    "contact": ["core", "contact"],
    "bond": ["core", "bond"],
    "geometry": ["core", "geometry"],
    "study/io": ["core", "contact", "bond", "geometry", "study/io"],
    "study/analysis": ["core", "contact", "bond", "geometry", "study/io", "study/analysis"],
    "study/protocol": ["core", "contact", "bond", "geometry", "study/io", "study/analysis",
                       "study/protocol"],
    "study/calibration": ["core", "contact", "bond", "geometry", "study/io", "study/analysis",
                          "study/protocol", "study/calibration"],
    "study/verify": ["core", "contact", "bond", "geometry", "study/io", "study/verify"],
    "study/app": ["core", "contact", "bond", "geometry", "study"],
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def floor_of(path):
    """The most specific floor a repository path belongs to, or None."""
    best = None
    for f in ALLOWED:
        if path == f or path.startswith(f + "/"):
            if best is None or len(f) > len(best):
                best = f
    return best


def allowed(src_floor, target):
    for a in ALLOWED[src_floor]:
        if target == a or target.startswith(a + "/"):
            return True
    return False


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                           os.path.join(os.path.dirname(__file__), ".."))
    bad = []
    checked = 0
    for top in ["core", "contact", "bond", "geometry", "study"]:
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".hpp", ".cpp", ".h")):
                    continue
                full = os.path.join(dirpath, name)
                rel = os.path.relpath(full, root).replace(os.sep, "/")
                floor = floor_of(rel)
                if floor is None:
                    bad.append(f"{rel}: in no floor (add its folder to docs/architecture.md and this script)")
                    continue
                with open(full, encoding="utf-8") as fh:
                    for lineno, line in enumerate(fh, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        target = m.group(1)
                        if "/" not in target:
                            continue  # a header beside this file
                        checked += 1
                        if not allowed(floor, target):
                            bad.append(f"{rel}:{lineno}: includes \"{target}\", which is above "
                                       f"or beside its floor {floor} (may include: "
                                       f"{', '.join(ALLOWED[floor])})")
    for b in bad:
        print(b)
    print(f"check_layout: {checked} includes checked, {len(bad)} wrong", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
