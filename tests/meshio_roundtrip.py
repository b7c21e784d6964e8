#!/usr/bin/python3
"""Files written by svkit, read back by a reader that is not svkit's: meshio.

Usage: /usr/bin/python3 tests/meshio_roundtrip.py <svkit-cli> <data-dir>

Runs `svkit convert` on data files and on small meshes made here, then checks
with Debian's python3-meshio that the written PLY / OFF / OBJ files hold the
input's points exactly (float32 bit-exact, or double where svkit wrote double)
and the input's faces. The expected values come from parsing the inputs here
with numpy, independently of svkit.
"""
import os
import subprocess
import sys
import tempfile

import meshio
import numpy as np

FAILURES = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILURES.append(what)


def convert(cli, src, dst, *extra):
    cmd = [cli, "convert", src, dst, "--quiet", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise SystemExit(f"'{' '.join(cmd)}' failed with exit code {r.returncode}:\n{r.stderr}")


def read_binary_pcd(path):
    """Minimal PCD reader for DATA binary files with F4 fields (the lidar frames)."""
    with open(path, "rb") as f:
        data = f.read()
    header = {}
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode().strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        header[key] = vals
        if key == "DATA":
            break
    assert header["DATA"] == ["binary"], header["DATA"]
    assert set(header["TYPE"]) == {"F"} and set(header["SIZE"]) == {"4"}
    fields = header["FIELDS"]
    n = int(header["POINTS"][0])
    arr = np.frombuffer(data, dtype="<f4", count=n * len(fields), offset=pos).reshape(n, len(fields))
    return {name: arr[:, k] for k, name in enumerate(fields)}


def read_ascii_pcd(path):
    with open(path) as f:
        lines = f.read().splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("DATA")) + 1
    fields = next(l.split()[1:] for l in lines if l.startswith("FIELDS"))
    arr = np.array([[np.float32(t) for t in l.split()] for l in lines[start:] if l.strip()], dtype=np.float32)
    return {name: arr[:, k] for k, name in enumerate(fields)}


def points_of(cols):
    return np.stack([cols["x"], cols["y"], cols["z"]], axis=1)


def check_cloud(label, written, expected_xyz, expected_data):
    m = meshio.read(written)
    check(m.points.shape == expected_xyz.shape, f"{label}: {m.points.shape[0]} points read by meshio")
    if m.points.shape != expected_xyz.shape:
        return
    # Bit-exact: float32 input written as float32 (or double) compares equal.
    check(np.array_equal(m.points.astype(np.float64), expected_xyz.astype(np.float64)),
          f"{label}: positions equal the input exactly")
    for name, values in expected_data.items():
        got = m.point_data.get(name)
        check(got is not None and np.array_equal(np.asarray(got, dtype=np.float64), values.astype(np.float64)),
              f"{label}: point attribute '{name}' equals the input")


def write_off(path, verts, faces):
    with open(path, "w") as f:
        f.write(f"OFF\n{len(verts)} {len(faces)} 0\n")
        for v in verts:
            f.write(" ".join(repr(float(c)) for c in v) + "\n")
        for face in faces:
            f.write(f"{len(face)} " + " ".join(str(i) for i in face) + "\n")


def write_ply_with_normals(path, verts, faces):
    with open(path, "w") as f:
        f.write(f"ply\nformat ascii 1.0\nelement vertex {len(verts)}\n")
        f.write("property double x\nproperty double y\nproperty double z\n")
        f.write("property float nx\nproperty float ny\nproperty float nz\n")
        f.write(f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
        for v in verts:
            f.write(" ".join(repr(float(c)) for c in v) + " 0 0 1\n")
        for face in faces:
            f.write(f"{len(face)} " + " ".join(str(i) for i in face) + "\n")


def first_line(path):
    with open(path) as f:
        return f.readline().strip()


def triangulate(faces):
    tris = []
    for face in faces:
        for k in range(1, len(face) - 1):
            tris.append([face[0], face[k], face[k + 1]])
    return np.array(tris, dtype=np.int64)


def check_mesh(label, written, verts, tris):
    m = meshio.read(written)
    check(np.array_equal(m.points.astype(np.float64), verts), f"{label}: {len(verts)} vertices equal the input")
    cells = [c.data for c in m.cells if c.type == "triangle"]
    got = np.concatenate(cells) if cells else np.zeros((0, 3), dtype=np.int64)
    check(np.array_equal(got.astype(np.int64), tris), f"{label}: {len(tris)} triangles equal the input")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    cli, data = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="svkit_meshio_") as tmp:
        # A real lidar frame: x y z intensity, float32, binary PCD.
        lidar = os.path.join(data, "lidar", "251370668.pcd")
        cols = read_binary_pcd(lidar)
        xyz = points_of(cols)
        check(len(xyz) == 69088, "lidar frame has 69088 points (numpy parse)")
        for enc in ("binary", "ascii"):
            out = os.path.join(tmp, f"lidar_{enc}.ply")
            convert(cli, lidar, out, "--encoding", enc)
            check_cloud(f"lidar -> PLY {enc}", out, xyz, {"intensity": cols["intensity"]})

        # An ascii PCD with normals (the bunny scan).
        bunny = os.path.join(data, "registration", "bun0.pcd")
        bcols = read_ascii_pcd(bunny)
        out = os.path.join(tmp, "bunny.ply")
        convert(cli, bunny, out)
        check_cloud("bun0 -> PLY binary", out, points_of(bcols),
                    {"nx": bcols["normal_x"], "ny": bcols["normal_y"], "nz": bcols["normal_z"]})

        # Far from the origin (UTM-like): double precision must survive.
        verts = np.array([[512345.123456789, 5412345.987654321, 12.25], [512346.5, 5412345.0, 12.0],
                          [512346.0, 5412346.75, 13.125], [512345.0, 5412346.0, 12.5]], dtype=np.float64)
        faces = [[0, 1, 2], [0, 2, 3]]
        src = os.path.join(tmp, "utm.off")
        write_off(src, verts, faces)
        for name, extra in (("utm.ply", []), ("utm_ascii.ply", ["--encoding", "ascii"]), ("utm.obj", []),
                            ("utm2.off", [])):
            out = os.path.join(tmp, name)
            convert(cli, src, out, *extra)
            check_mesh(f"OFF -> {name}", out, verts, triangulate(faces))
        # OFF is plain `OFF` (the only header meshio reads) unless the mesh
        # has colours: normals are not written to OFF.
        src = os.path.join(tmp, "normals.ply")
        write_ply_with_normals(src, verts, faces)
        out = os.path.join(tmp, "normals.off")
        convert(cli, src, out)
        check(first_line(out) == "OFF", "PLY mesh with normals -> OFF: header is plain OFF")
        check_mesh("PLY mesh with normals -> OFF", out, verts, triangulate(faces))
        out = os.path.join(tmp, "bunny.off")
        convert(cli, bunny, out)
        check_cloud("bun0 (normals) -> OFF", out, points_of(bcols), {})

        # Polygons are fan-triangulated.
        quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 1.5, 0.25]], dtype=np.float64)
        src = os.path.join(tmp, "poly.off")
        write_off(src, quad, [[0, 1, 2, 3, 4]])
        out = os.path.join(tmp, "poly.ply")
        convert(cli, src, out)
        check_mesh("OFF pentagon -> PLY", out, quad, triangulate([[0, 1, 2, 3, 4]]))

    total = "all checks passed" if not FAILURES else f"{len(FAILURES)} checks failed"
    print(total)
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
