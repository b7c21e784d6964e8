#!/usr/bin/python3
"""PCD files written by svkit, read back by a reader that is not svkit's: PCL.

Usage: /usr/bin/python3 tests/pcl_reads_svkit_pcd.py <svkit-cli> <data-dir> <pcl_pcd2ply>

svkit writes the HDL-32E frame as PCD in all three DATA encodings (binary,
ascii, binary_compressed) and the organised Kinect scene test34 as
binary_compressed; PCL's own reader (pcl_pcd2ply, Debian's pcl-tools) turns
each into PLY, which meshio then reads. The points must equal the input
exactly (parsed here with numpy, independently of svkit), and the organised
scene must keep its 640 x 480 layout with the NaN points in place.
"""
import os
import subprocess
import sys
import tempfile

import meshio
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from meshio_roundtrip import FAILURES, check, convert, points_of, read_binary_pcd  # noqa: E402


def pcl_to_ply(tool, pcd, ply):
    r = subprocess.run([tool, "-format", "1", "-use_camera", "0", pcd, ply], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or not os.path.exists(ply):
        raise SystemExit(f"{tool} failed on {pcd} (exit {r.returncode}):\n{r.stdout}\n{r.stderr}")


def ply_header(path):
    """Header lines of a PLY file (PCL writes organised clouds with a range_grid
    element that meshio does not read, so the counts are checked here)."""
    with open(path, "rb") as f:
        data = f.read(1 << 16)
    return [l.decode().strip() for l in data[: data.index(b"end_header")].splitlines()]


def main():
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    cli, data, tool = sys.argv[1:4]
    with tempfile.TemporaryDirectory(prefix="svkit_pcl_") as tmp:
        lidar = os.path.join(data, "lidar", "251370668.pcd")
        cols = read_binary_pcd(lidar)
        xyz = points_of(cols).astype(np.float64)
        for enc in ("binary", "ascii", "compressed"):
            pcd = os.path.join(tmp, f"lidar_{enc}.pcd")
            ply = os.path.join(tmp, f"lidar_{enc}.ply")
            convert(cli, lidar, pcd, "--encoding", enc)
            pcl_to_ply(tool, pcd, ply)
            m = meshio.read(ply)
            same = m.points.shape == xyz.shape and np.array_equal(m.points.astype(np.float64), xyz)
            check(same, f"lidar -> svkit PCD {enc} -> PCL: {m.points.shape[0]} points equal the input")
            got = m.point_data.get("intensity")
            check(got is not None and np.array_equal(np.asarray(got, np.float64), cols["intensity"].astype(np.float64)),
                  f"lidar -> svkit PCD {enc} -> PCL: intensity equals the input")

        scene = os.path.join(data, "tabletop", "test34.pcd")
        pcd = os.path.join(tmp, "test34.pcd")
        ply = os.path.join(tmp, "test34.ply")
        convert(cli, scene, pcd, "--encoding", "compressed")
        pcl_to_ply(tool, pcd, ply)
        header = ply_header(ply)
        check("obj_info num_cols 640" in header and "obj_info num_rows 480" in header,
              "test34 -> svkit PCD compressed -> PCL: organised 640 x 480 layout kept")
        check("element range_grid 307200" in header, "test34 -> svkit PCD compressed -> PCL: 307200 grid cells")
        check("element vertex 173386" in header, "test34 -> svkit PCD compressed -> PCL: 173386 finite points")
        check("property uint label" in header and "property uchar red" in header,
              "test34 -> svkit PCD compressed -> PCL: label and colour fields kept")

    print("all checks passed" if not FAILURES else f"{len(FAILURES)} checks failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
