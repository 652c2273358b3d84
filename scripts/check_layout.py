#!/usr/bin/env python3
"""Checks the floors of the source tree: no file includes a folder above its own.

Usage: scripts/check_layout.py [ROOT]    (exit 1 and one line per wrong arrow)

The floors and what each may include are those of docs/architecture.md. A folder
may include itself and every folder listed for it; anything else is an arrow
upward (or sideways between physics folders) and fails. A second rule: only
core/exec/ uses OpenMP -- no other source or test file has an `#pragma omp`
(regions, loops, criticals, also `omp simd`: core/exec/simd.hpp has the vector
loops), includes <omp.h> or calls omp_set_num_threads; the others call
core/exec (team_region, parallel_for, team_reduce, set_thread_count, ...).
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
OPENMP = [
    (re.compile(r'^\s*#\s*pragma\s+omp\b|_Pragma\s*\(\s*"\s*omp\b'), "an OpenMP pragma"),
    (re.compile(r'^\s*#\s*include\s*<omp\.h>'), "includes <omp.h>"),
    (re.compile(r'\bomp_set_num_threads\b'), "sets the thread count (omp_set_num_threads)"),
]
OPENMP_HOME = "core/exec"
OPENMP_TOPS = ["core", "contact", "bond", "geometry", "study", "tests"]


def openmp_outside_exec(root):
    """file:line of every OpenMP use outside core/exec/."""
    bad = []
    for top in OPENMP_TOPS:
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".hpp", ".cpp", ".h")):
                    continue
                full = os.path.join(dirpath, name)
                rel = os.path.relpath(full, root).replace(os.sep, "/")
                if rel.startswith(OPENMP_HOME + "/"):
                    continue
                with open(full, encoding="utf-8") as fh:
                    for lineno, line in enumerate(fh, 1):
                        code = line.split("//", 1)[0]  # a comment may name what it avoids
                        for pattern, what in OPENMP:
                            if pattern.search(code):
                                bad.append(f"{rel}:{lineno}: {what} outside {OPENMP_HOME}/ (threads and "
                                           f"vector loops go through {OPENMP_HOME}/; see its parallel.hpp)")
    return bad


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
    omp = openmp_outside_exec(root)
    for b in bad + omp:
        print(b)
    print(f"check_layout: {checked} includes checked, {len(bad)} wrong; "
          f"{len(omp)} OpenMP uses outside {OPENMP_HOME}/", file=sys.stderr)
    return 1 if bad or omp else 0


if __name__ == "__main__":
    sys.exit(main())
