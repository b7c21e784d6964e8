"""Runs every svkit command (and mkdir) of README.md's ```sh blocks as written, in a scratch
folder that holds only `data` (a link to the repository's data/) and
`build/bin/svkit` (a link to the program under test), and checks that each
exits 0 and that afterwards the folder holds nothing new but `out/`.

The capture commands name `capture.pcap`, which data/ does not ship; they are
run and must fail with exit code 2 (a missing input) and write nothing.

usage: readme_examples.py SVKIT README DATA_DIR
"""
import os
import re
import shlex
import subprocess
import sys
import tempfile


def commands(readme):
    """The shell commands of the ```sh blocks, continuation lines joined."""
    out = []
    for block in re.findall(r"```sh\n(.*?)```", readme, re.S):
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            line = line.split(" #")[0].strip() if not line.lstrip().startswith("#") else ""
            # The examples of svkit itself (the set-up and test blocks build
            # the project and are what CI runs).
            if line and (line.startswith("build/bin/svkit ") or line.startswith("mkdir ")):
                out.append(line)
    return out


def main():
    svkit, readme_path, data = sys.argv[1:4]
    with open(readme_path, encoding="utf-8") as f:
        cmds = commands(f.read())
    assert len(cmds) >= 15, f"only {len(cmds)} commands found in {readme_path}"
    failures = []
    with tempfile.TemporaryDirectory() as root:
        os.symlink(os.path.abspath(data), os.path.join(root, "data"))
        os.makedirs(os.path.join(root, "build", "bin"))
        os.symlink(os.path.abspath(svkit), os.path.join(root, "build", "bin", "svkit"))
        before = set(os.listdir(root))
        for cmd in cmds:
            r = subprocess.run(cmd, shell=True, cwd=root, capture_output=True, text=True, timeout=600)
            wanted = 2 if "capture.pcap" in shlex.split(cmd) else 0
            status = "ok" if r.returncode == wanted else "FAILED"
            print(f"{status} (exit {r.returncode}, expected {wanted}): {cmd}")
            if r.returncode != wanted:
                failures.append(cmd + "\n" + r.stderr.strip())
        new = set(os.listdir(root)) - before
        if new != {"out"}:
            failures.append(f"the examples left {sorted(new)} beside data/, not only out/")
        for sub in ("frames", "meshes"):
            if os.path.exists(os.path.join(root, "out", sub)):
                failures.append(f"a failed capture example left out/{sub}")
    for f in failures:
        print("FAILURE:", f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
