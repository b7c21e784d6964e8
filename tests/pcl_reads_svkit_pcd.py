#!/usr/bin/python3
"""PCD files written by svkit, read back by a reader that is not svkit's: PCL.

Usage: /usr/bin/python3 tests/pcl_reads_svkit_pcd.py <svkit-cli> <data-dir> <pcl_pcd2ply> \
           <pcl_convert_pcd_ascii_binary>

svkit writes the HDL-32E frame as PCD in all three DATA encodings (binary,
ascii, binary_compressed) and the organised Kinect scene test34 as
binary_compressed; PCL's own reader (pcl_pcd2ply, Debian's pcl-tools) turns
each into PLY, which meshio then reads. The points must equal the input
exactly (parsed here with numpy, independently of svkit), and the organised
scene must keep its 640 x 480 layout with the NaN points in place.

Colours: a cloud with known colours (written here as ASCII PLY) goes through
svkit to PCD in every encoding; PCL's reader (pcl_convert_pcd_ascii_binary,
which loads the file and writes it back as binary PCD) must give the same
packed 0x00RRGGBB values, parsed here from PCL's binary output.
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


# Colours with each channel's high bit set and clear (a packed rgb read as a
# float number instead of its bits loses them).
COLOURS = np.array([[186, 172, 172], [5, 48, 61], [255, 255, 255], [0, 0, 0], [128, 0, 255], [1, 2, 3]],
                   dtype=np.uint32)


def write_coloured_ply(path):
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\nelement vertex %d\n" % len(COLOURS))
        f.write("property float x\nproperty float y\nproperty float z\n")
        f.write("property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
        for i, (r, g, b) in enumerate(COLOURS):
            f.write(f"{i} {0.5 * i} 1 {r} {g} {b}\n")


def read_pcl_binary_pcd(path):
    """Fields of a DATA binary PCD (any TYPE and SIZE, COUNT 1), by name."""
    with open(path, "rb") as f:
        data = f.read()
    pos = data.index(b"DATA binary\n") + len(b"DATA binary\n")
    header = {l.split()[0]: l.split()[1:] for l in data[:pos].decode().splitlines() if l and not l.startswith("#")}
    kinds = {"F": "f", "U": "u", "I": "i"}
    dtype = np.dtype([(name, "<" + kinds[t] + s) for name, t, s in zip(header["FIELDS"], header["TYPE"], header["SIZE"])])
    return np.frombuffer(data, dtype=dtype, count=int(header["POINTS"][0]), offset=pos), header


def check_colours(cli, tool, tmp):
    src = os.path.join(tmp, "colours.ply")
    write_coloured_ply(src)
    want = (COLOURS[:, 0] << 16) | (COLOURS[:, 1] << 8) | COLOURS[:, 2]
    for enc in ("binary", "ascii", "compressed"):
        pcd = os.path.join(tmp, f"colours_{enc}.pcd")
        back = os.path.join(tmp, f"colours_{enc}_pcl.pcd")
        convert(cli, src, pcd, "--encoding", enc)
        r = subprocess.run([tool, pcd, back, "1"], capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or not os.path.exists(back):
            raise SystemExit(f"{tool} failed on {pcd} (exit {r.returncode}):\n{r.stdout}\n{r.stderr}")
        rec, header = read_pcl_binary_pcd(back)
        got = rec["rgb"].view("<u4") & 0xFFFFFF if "rgb" in rec.dtype.names else None
        check(got is not None and np.array_equal(got, want),
              f"colours -> svkit PCD {enc} -> PCL: rgb {[] if got is None else got[:2].tolist()} equals "
              f"{want[:2].tolist()} (red 186 stays 186)")


def main():
    if len(sys.argv) != 5:
        raise SystemExit(__doc__)
    cli, data, tool, convert_tool = sys.argv[1:5]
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
        check_colours(cli, convert_tool, tmp)

    print("all checks passed" if not FAILURES else f"{len(FAILURES)} checks failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
