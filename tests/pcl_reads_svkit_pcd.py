#!/usr/bin/python3
"""PCD files written by svkit, read back by a reader that is not svkit's: PCL.

Usage: /usr/bin/python3 tests/pcl_reads_svkit_pcd.py <svkit-cli> <data-dir> <pcl_pcd2ply> \
           <pcl_convert_pcd_ascii_binary> <pcl_ply2obj> <pcl_normal_estimation>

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

Precision: positions that float32 holds within 1e-4 (voxel centroids of a
LiDAR frame, a LiDAR mesh) are written as float32, which PCL's tools read:
pcl_pcd2ply and pcl_normal_estimation on `svkit filter --voxel`, pcl_ply2obj
on `svkit mesh`, each compared with the same command's `--precision double`
output.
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


# svkit's float32 rounding (precision auto) is at most 1e-4; pcl_ply2obj prints
# 6 significant digits, up to 5e-6 x |coordinate| more.
FLOAT_TOLERANCE = 1e-4
OBJ_PRINT_RELATIVE = 5e-6


def run(cmd, output=None):
    """Runs a tool; with `output`, success is that file existing (pcl_ply2obj
    exits 1 after writing its file)."""
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if (r.returncode != 0) if output is None else not os.path.exists(output):
        raise SystemExit(f"'{' '.join(cmd)}' failed with exit code {r.returncode}:\n{r.stdout}\n{r.stderr}")
    return r


def pcd_fields(path):
    with open(path, "rb") as f:
        head = f.read(1024).split(b"DATA")[0].decode()
    h = {l.split()[0]: l.split()[1:] for l in head.splitlines() if l and not l.startswith("#")}
    return dict(zip(h["FIELDS"], zip(h["TYPE"], h["SIZE"])))


def check_precision(cli, data, tools, tmp):
    pcd2ply, convert_tool, ply2obj, normals = tools
    lidar = os.path.join(data, "lidar", "251370668.pcd")
    v, vd = os.path.join(tmp, "voxel.pcd"), os.path.join(tmp, "voxel_double.pcd")
    run([cli, "filter", "-q", lidar, "-o", v, "--voxel", "0.2"])
    run([cli, "filter", "-q", lidar, "-o", vd, "--voxel", "0.2", "--precision", "double"])
    check(pcd_fields(v)["x"] == ("F", "4"), "filter --voxel: centroids written as float32 (precision auto)")
    check(pcd_fields(vd)["x"] == ("F", "8"), "filter --voxel --precision double: written as double")
    exact = np.stack([read_pcl_binary_pcd(vd)[0][a] for a in "xyz"], axis=1)
    ply = os.path.join(tmp, "voxel.ply")
    pcl_to_ply(pcd2ply, v, ply)
    got = meshio.read(ply).points.astype(np.float64)
    check(got.shape == exact.shape and np.abs(got - exact).max() <= FLOAT_TOLERANCE and np.abs(got).max() > 1,
          f"filter --voxel -> PCL pcl_pcd2ply: {got.shape[0]} centroids within {FLOAT_TOLERANCE}")
    n, nb = os.path.join(tmp, "normals.pcd"), os.path.join(tmp, "normals_binary.pcd")
    r = run([normals, v, n, "-k", "10"])
    check("Failed to find match" not in r.stdout + r.stderr, "filter --voxel -> pcl_normal_estimation finds x y z")
    run([convert_tool, n, nb, "1"])
    rec = read_pcl_binary_pcd(nb)[0]
    xyz = np.stack([rec[a] for a in "xyz"], axis=1).astype(np.float64)
    nrm = np.stack([rec[a] for a in ("normal_x", "normal_y", "normal_z")], axis=1).astype(np.float64)
    ok = np.isfinite(nrm).all(axis=1)
    check(xyz.shape == exact.shape and np.abs(xyz - exact).max() <= FLOAT_TOLERANCE and ok.mean() > 0.9 and
          np.allclose(np.linalg.norm(nrm[ok], axis=1), 1.0, atol=1e-4),
          f"filter --voxel -> pcl_normal_estimation: points kept, {ok.mean():.3f} of the normals unit")

    m, md, obj = os.path.join(tmp, "mesh.ply"), os.path.join(tmp, "mesh_double.ply"), os.path.join(tmp, "mesh.obj")
    run([cli, "mesh", "-q", lidar, "-o", m])
    run([cli, "mesh", "-q", lidar, "-o", md, "--precision", "double"])
    check("property float x" in ply_header(m) and "property double x" in ply_header(md),
          "mesh: float32 positions (auto), double with --precision double")
    run([ply2obj, m, obj], output=obj)
    with open(obj) as f:
        verts = np.array([[float(t) for t in l.split()[1:4]] for l in f if l.startswith("v ")], dtype=np.float64)
    exact = meshio.read(md).points.astype(np.float64)
    bound = FLOAT_TOLERANCE + OBJ_PRINT_RELATIVE * np.abs(exact).max()
    check(verts.shape == exact.shape and np.abs(verts - exact).max() <= bound and np.abs(verts).max() > 1,
          f"mesh -> PCL pcl_ply2obj: {verts.shape[0]} vertices within {bound:.2g} (not 0 0 0)")


def main():
    if len(sys.argv) != 7:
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
        check_precision(cli, data, (tool, convert_tool, sys.argv[5], sys.argv[6]), tmp)

    print("all checks passed" if not FAILURES else f"{len(FAILURES)} checks failed")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
