"""The examples of examples/python/ run as their docstrings show and write what they say."""
import os
import pathlib
import subprocess
import sys

import numpy as np

from conftest import DATA, SOURCE

EXAMPLES = SOURCE / "examples" / "python"


def run(tmp_path, script, *args):
    env = dict(os.environ, SVKIT_SHOW="0")
    r = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_mesh_frame(tmp_path):
    out = run(tmp_path, "mesh_frame.py", DATA / "lidar" / "251370668.pcd", "frame.ply")
    assert "wrote frame.ply" in out and (tmp_path / "frame.ply").stat().st_size > 0


def test_segment_tabletop(tmp_path):
    out = run(tmp_path, "segment_tabletop.py", DATA / "tabletop" / "test57.pcd", "labels.txt")
    assert "mean IoU" in out
    labels = np.loadtxt(tmp_path / "labels.txt", dtype=np.int32)
    assert labels.size == 640 * 480 and labels.max() >= 1


def test_localize_pile(tmp_path):
    out = run(tmp_path, "localize_pile.py", 1, 3)
    assert "high-match rate" in out and "-> part" in out
