"""Paths the tests get from ctest (tests/CMakeLists.txt): the svkit program and
the data folder. The package itself comes from PYTHONPATH (build/python)."""
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("SVKIT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
DATA = SOURCE / "data"
CLI = os.environ.get("SVKIT_CLI", str(SOURCE / "build" / "bin" / "svkit"))


@pytest.fixture
def data():
    return DATA


@pytest.fixture
def cli(tmp_path):
    """Runs `svkit ARGS -q` in tmp_path; fails the test on a non-zero exit."""

    def run(*args):
        r = subprocess.run([CLI, *map(str, args), "-q"], cwd=tmp_path, capture_output=True, text=True)
        assert r.returncode == 0, f"svkit {' '.join(map(str, args))}: {r.stderr}"
        return r.stdout

    return run
