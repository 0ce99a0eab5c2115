#!/usr/bin/python3
"""Checks the layering of the source folders (ctest `layering`; docs/contributing.md, "Layers").

usage: cmake/check_layering.py [SOURCE_DIR]

Reads every #include "FOLDER/..." of the C++ files under the top-level folders and fails if
  - the folders' includes form a cycle (one folder including another that includes it back,
    directly or through others), or
  - a lower folder (core, contact, parallel, engine, boundaries) includes analysis/, sweeps/,
    cases/ or app/, or any folder includes one above it in the declared order.
Prints each offending include with its file and line.
"""
import os
import re
import sys

# Bottom to top; a folder may include only folders before it (and itself).
LAYERS = ["core", "contact", "parallel", "engine", "boundaries", "analysis", "cases", "sweeps", "app"]
USERS = ["tests", "bench"]  # above everything, included by nothing
INCLUDE = re.compile(r'^\s*#\s*include\s+"([a-z_]+)/')


def includes(root):
    """(folder, included folder, file, line number) for every project include."""
    for top in LAYERS + USERS:
        for d, _, files in os.walk(os.path.join(root, top)):
            for name in files:
                if not name.endswith((".hpp", ".cpp", ".h")):
                    continue
                path = os.path.join(d, name)
                with open(path, encoding="utf-8", errors="replace") as f:
                    for n, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if m and m.group(1) != top:
                            yield top, m.group(1), os.path.relpath(path, root), n


def find_cycle(edges):
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt]
            if nxt not in state:
                c = visit(nxt, stack + [nxt])
                if c:
                    return c
        state[node] = "done"
        return None

    for node in sorted(edges):
        if node not in state:
            c = visit(node, [node])
            if c:
                return c
    return None


def main():
    if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    edges, bad = {}, []
    rank = {name: i for i, name in enumerate(LAYERS)}
    for top, inc, path, n in includes(root):
        edges.setdefault(top, set()).add(inc)
        if inc in USERS:
            bad.append(f"{path}:{n}: {top}/ includes {inc}/, which nothing may include")
        elif inc not in rank:
            continue  # a system or third-party path
        elif top in rank and rank[inc] > rank[top]:
            bad.append(f"{path}:{n}: {top}/ includes {inc}/, a layer above it ({' < '.join(LAYERS)})")
    cycle = find_cycle(edges)
    if cycle:
        bad.append("the folders' includes form a cycle: " + " -> ".join(cycle))
    for b in bad:
        print(b)
    if not bad:
        print("layering ok: " + " < ".join(LAYERS) + " (tests/, bench/ on top)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
