"""Checks that svkit's modules depend on each other only as doc/architecture.md allows.

Each src/<module>/ folder is a module; a public header include/svkit/<stage>.h
belongs to the module whose folder holds <stage>.cpp (or to the module named
below for headers without a .cpp of that name). Every `#include "..."` of a
module's files, and of its public headers, must name its own module or one it
may use. Run: python3 module_dependencies.py SOURCE_DIR
"""
import os
import re
import sys

ALLOWED = {
    "core": set(),
    "io": {"core"},
    "capture": {"core"},
    "lidar": {"core"},
    "segment": {"core"},
    "registration": {"core"},
    "synth": {"core", "io"},
}
# Public headers whose module is not given by a .cpp of the same name.
HEADER_MODULE = {
    "error": "core", "progress": "core", "parallel": "core",
    "features": "registration", "fpfh": "registration",
    "pcap": "capture", "velodyne": "capture", "render": "io", "eval": "segment",
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def main(root):
    src = os.path.join(root, "src")
    modules = sorted(d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d)))
    if set(modules) != set(ALLOWED):
        print(f"modules in src/ {modules} differ from the allowed table {sorted(ALLOWED)}")
        return 1
    owner = dict(HEADER_MODULE)
    for m in modules:
        for f in os.listdir(os.path.join(src, m)):
            if f.endswith(".cpp"):
                owner.setdefault(f[:-4], m)

    def module_of(include, here):
        if include.startswith("svkit/"):
            stage = include[len("svkit/"):-len(".h")]
            if stage not in owner:
                raise KeyError(f"{here}: no module owns public header {include}")
            return owner[stage]
        return include.split("/")[0] if "/" in include else None  # same-folder include

    bad = []
    files = [(m, os.path.join(src, m, f)) for m in modules for f in os.listdir(os.path.join(src, m))
             if f.endswith((".cpp", ".h"))]
    include_dir = os.path.join(root, "include", "svkit")
    files += [(owner.get(f[:-2]), os.path.join(include_dir, f)) for f in os.listdir(include_dir) if f.endswith(".h")]
    for m, path in files:
        if m is None:
            bad.append(f"{path}: belongs to no module (add it to HEADER_MODULE)")
            continue
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        for include in INCLUDE.findall(text):
            dep = module_of(include, path)
            if dep is None or dep == m:
                continue
            if dep not in ALLOWED[m]:
                bad.append(f"{os.path.relpath(path, root)}: module {m} includes {include} of module {dep}")
    for b in bad:
        print(b)
    print(f"{len(files)} files checked, {len(bad)} includes against the allowed directions")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
