#!/usr/bin/env python3
"""Checks that the source tree keeps its layering: a file includes only headers
of its own layer or of the layers it depends on (the same graph the CMake
targets link), and no two headers include each other, directly or not.

    scripts/check-layers.py        # exit 0 and a summary, or one line per violation

Tests and benchmarks may include any layer; they are checked for cycles only.
"""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Each layer and the layers it may include (directly; the closure is taken below).
LAYERS = {
    "core/util": [],
    "core/scene": ["core/util"],
    "core/sampling": ["core/util"],
    "core/frame": ["core/scene"],
    "core/adaptive": ["core/frame"],
    "core/protocol": ["core/frame"],
    "core/render": ["core/sampling", "core/frame", "core/adaptive"],
    "core/image": ["core/frame"],
    "core/loader": ["core/scene"],
    "client/session": ["core/render", "core/protocol"],
    "client/net": ["client/session"],
    "client": ["client/net"],
    "server/farm": ["core/protocol", "core/adaptive"],
    "server/app": ["server/farm", "core/image"],
    "server/display": ["server/app", "core/loader"],
    "server": ["server/display", "server/app", "server/farm", "core/loader", "core/image"],
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def closure(layer, seen=None):
    seen = set() if seen is None else seen
    for dep in LAYERS[layer]:
        if dep not in seen:
            seen.add(dep)
            closure(dep, seen)
    return seen


def layer_of(path):
    folder = os.path.dirname(path)
    while folder and folder not in LAYERS:
        folder = os.path.dirname(folder)
    return folder or None


def sources():
    for top in ("core", "client", "server", "tests", "bench"):
        for folder, _, files in os.walk(os.path.join(ROOT, top)):
            for name in files:
                if name.endswith((".h", ".cpp")):
                    yield os.path.relpath(os.path.join(folder, name), ROOT)


def main():
    includes = {}
    problems = []
    for path in sources():
        with open(os.path.join(ROOT, path), encoding="utf-8") as f:
            includes[path] = INCLUDE.findall(f.read())
    for path, targets in includes.items():
        for target in targets:
            if not os.path.exists(os.path.join(ROOT, target)):
                problems.append(f"{path}: includes {target}, which does not exist")
                continue
            own, theirs = layer_of(path), layer_of(target)
            if own is None or theirs is None or own == theirs or path.endswith("_test.cpp"):
                continue
            if theirs not in closure(own):
                problems.append(f"{path}: layer {own} includes {target} of layer {theirs}")
    # Include cycles among headers: depth-first search with colours.
    colour = {}

    def visit(header, stack):
        colour[header] = "grey"
        for target in includes.get(header, []):
            if not target.endswith(".h"):
                continue
            if colour.get(target) == "grey":
                cycle = stack[stack.index(target):] + [target] if target in stack else [header, target]
                problems.append("include cycle: " + " -> ".join(cycle))
            elif target not in colour:
                visit(target, stack + [target])
        colour[header] = "black"

    for header in sorted(h for h in includes if h.endswith(".h")):
        if header not in colour:
            visit(header, [header])
    for problem in problems:
        print(problem)
    if problems:
        return 1
    print(f"layers: {len(includes)} files, every include points down the layer graph, no cycles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
