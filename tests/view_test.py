#!/usr/bin/env python3
"""svkit view in a real browser: writes a page from data/ files, loads it from
file:// in headless chromium (software WebGL), and checks what it drew.

  view_test.py SVKIT DATA_DIR CASE [CHROMIUM]     CASE = lidar_mesh | tabletop | broken

lidar_mesh: svkit mesh on an HDL-32E frame, then a page of the mesh; the page
  must draw exactly the faces of the PLY file (counted from its header here).
tabletop: svkit segment on a tabletop scene, then a page coloured by instance
  with --budget below the point count; the page must draw exactly the budget's
  points, list every instance in its legend, and its screenshot must show at
  least as many distinct instance colours as there are instances.
broken: the tabletop page with one identifier of its script spoilt: the same
  checks must fail (so they can).

Every case: no script or console error in the page (its status element says
"ok"), and a screenshot of the drawing alone (#noui) with a share of
non-background pixels above MIN_SHARE.
"""
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

# A page that drew its geometry covers well over this share of the window
# with it (the sparse LiDAR mesh about 4 %, the tabletop cloud over 20 %); a
# page whose script failed covers none.
MIN_SHARE = 0.01
WINDOW = (800, 600)
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--disable-gpu-sandbox", "--hide-scrollbars", "--mute-audio", f"--window-size={WINDOW[0]},{WINDOW[1]}"]
# An instance with this many points on the page is big enough to show its colour on the screenshot.
MIN_KEPT = 5
# The tabletop page's camera: at the depth camera, looking at the table (y is down in its frame).
EYE, TARGET, UP, FOV_DEG = (0.0, 0.0, 0.0), (-0.09, -0.06, 1.15), (0.0, -1.0, 0.0), 40.0
BUDGET = 40000  # below the tabletop scene's 173,386 finite points, so the page thins


def chromium():
    if len(sys.argv) > 4:
        return sys.argv[4]
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("view_test: no chromium found (Debian package chromium, installed by scripts/setup.sh)")


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)
    if r.returncode != 0:
        sys.exit(f"view_test: {' '.join(cmd)} exited {r.returncode}\n{r.stdout}\n{r.stderr}")
    return r.stdout


def browse(page, shot):
    """Loads the page (URL with #noui: the drawing alone on screen, the panel still in the DOM) once, writes
    a screenshot to `shot` and returns the DOM after the page's script ran."""
    env = dict(os.environ, DBUS_SESSION_BUS_ADDRESS="disabled:")
    url = "file://" + os.path.abspath(page) + "#noui"
    with tempfile.TemporaryDirectory() as profile:
        flags = CHROMIUM_FLAGS + [f"--user-data-dir={profile}", f"--screenshot={shot}", "--dump-dom"]
        return run([chromium()] + flags + [url], env=env)


def read_png(path):
    """8-bit RGB or RGBA PNG -> (width, height, rows of (r, g, b) tuples); a reader of its own."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, f"unsupported PNG (depth {depth}, type {ctype})"
            channels = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * channels:x * channels + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def ply_count(path, element):
    with open(path, "rb") as f:
        for line in f:
            if line.startswith(b"end_header"):
                break
            m = re.match(rb"element %s (\d+)" % element.encode(), line)
            if m:
                return int(m.group(1))
    sys.exit(f"view_test: no element {element} in {path}")


def status(dom):
    m = re.search(r'<div id="svkit-status"([^>]*)>([^<]*)', dom)
    if not m:
        return {}, ""
    return dict(re.findall(r'data-([a-z]+)="([^"]*)"', m.group(1))), m.group(2)


def check_page(page, shot, expect_points, expect_triangles, instances=None, shown=None):
    """Returns the list of failed checks (empty = the page drew what it was given)."""
    failed = []
    dom = browse(page, shot)
    attrs, text = status(dom)
    print(f"  status: {attrs} '{text}'")
    if attrs.get("state") != "ok":
        failed.append(f"page state {attrs.get('state')!r}, not 'ok': {text}")
    if attrs.get("points") != str(expect_points):
        failed.append(f"drew {attrs.get('points')} points, expected {expect_points}")
    if attrs.get("triangles") != str(expect_triangles):
        failed.append(f"drew {attrs.get('triangles')} triangles, expected {expect_triangles}")
    legend = re.findall(r'<li data-color="(\d+),(\d+),(\d+)"><span[^>]*></span>(-?\d+):', dom)
    w, h, rows = read_png(shot)
    background = rows[0][0]
    hist = {}
    for row in rows:
        for px in row:
            hist[px] = hist.get(px, 0) + 1
    share = 1.0 - hist.get(background, 0) / (w * h)
    print(f"  screenshot {w} x {h}: {share:.1%} non-background pixels, {len(hist)} colours")
    if share < MIN_SHARE:
        failed.append(f"screenshot {share:.2%} non-background, below {MIN_SHARE:.0%}")
    if instances is not None:
        ids = {int(i) for (_, _, _, i) in legend if int(i) > 0}
        if ids != instances:
            failed.append(f"legend lists ids {sorted(ids)}, the file has instances {sorted(instances)}")
        # Points are drawn unshaded in svkit's bytes: an instance that is seen shows its exact colour.
        colour = {int(c[3]): tuple(map(int, c[:3])) for c in legend if int(c[3]) > 0}
        seen = {i for i in shown if hist.get(colour.get(i), 0) > 0}
        print(f"  {len(seen)} of the {len(shown)} instances with >= {MIN_KEPT} points on the page show their colour "
              f"({len(instances)} instances in all)")
        if seen != shown:
            failed.append(f"instances {sorted(shown - seen)} do not show their colour on the screenshot")
    return failed


def in_frame(p):
    """Whether p projects inside the tabletop page's window (perspective camera EYE -> TARGET, UP, FOV_DEG)."""
    def sub(a, b): return [a[i] - b[i] for i in range(3)]
    def dot(a, b): return sum(a[i] * b[i] for i in range(3))
    def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    def unit(a): n = math.sqrt(dot(a, a)); return [x / n for x in a]
    forward = unit(sub(TARGET, EYE))
    right = unit(cross(forward, UP))
    up = cross(right, forward)
    d = sub(p, EYE)
    z = dot(d, forward)
    if z <= 0:
        return False
    t = math.tan(math.radians(FOV_DEG) / 2)
    margin = 0.97  # a point at the very border may fall just outside the window
    return abs(dot(d, right)) < margin * z * t * WINDOW[0] / WINDOW[1] and abs(dot(d, up)) < margin * z * t


def instances_of(ply, budget):
    """Instance ids (> 0) of svkit segment's binary PLY (the int `label` vertex property, read here) that
    keep at least MIN_KEPT points inside the page's window when thinned to `budget` as svkit view documents it: point floor(j n / k)
    for j = 0..k-1."""
    with open(ply, "rb") as f:
        header = []
        for line in f:
            header.append(line.decode().strip())
            if line.startswith(b"end_header"):
                break
        body = f.read()
    assert "format binary_little_endian 1.0" in header, "expected a binary little-endian PLY"
    sizes = {"char": "b", "uchar": "B", "short": "h", "ushort": "H", "int": "i", "uint": "I", "float": "f",
             "double": "d", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I",
             "float32": "f", "float64": "d"}
    props, count, in_vertex = [], 0, False
    for line in header:
        p = line.split()
        if p[:2] == ["element", "vertex"]:
            count, in_vertex = int(p[2]), True
        elif p and p[0] == "element":
            in_vertex = False
        elif in_vertex and p[0] == "property":
            props.append((p[2], sizes[p[1]]))
    fmt = "<" + "".join(t for _, t in props)
    names = [n for n, _ in props]
    k = names.index("label")
    size = struct.calcsize(fmt)
    vertices = list(struct.iter_unpack(fmt, body[:count * size]))
    labels = [v[k] for v in vertices]
    xyz = [names.index(c) for c in "xyz"]
    kept = {}
    for j in range(min(budget, count)):
        v = vertices[j * count // min(budget, count)]
        if in_frame([v[i] for i in xyz]):
            kept[v[k]] = kept.get(v[k], 0) + 1
    return {i for i in set(labels) if i > 0}, {i for i, n in kept.items() if i > 0 and n >= MIN_KEPT}


def main():
    svkit, data, case = sys.argv[1:4]
    with tempfile.TemporaryDirectory() as tmp:
        page, shot = os.path.join(tmp, "page.html"), os.path.join(tmp, "page.png")
        if case == "lidar_mesh":
            mesh = os.path.join(tmp, "frame.ply")
            run([svkit, "mesh", os.path.join(data, "lidar", "251370668.pcd"), "-o", mesh, "-q",
                 "--report", os.path.join(tmp, "r.json")])
            run([svkit, "view", mesh, "-o", page, "--report", os.path.join(tmp, "r.json")])
            failed = check_page(page, shot, 0, ply_count(mesh, "face"))
        else:
            seg = os.path.join(tmp, "instances.ply")
            run([svkit, "segment", os.path.join(data, "tabletop", "test34.pcd"), "-o", seg])
            points = ply_count(seg, "vertex")
            if points <= BUDGET:
                sys.exit(f"view_test: {points} points, not above the budget {BUDGET}: the thinning is not tested")
            # Seen from the depth camera itself, no point hides another (each was seen from there).
            run([svkit, "view", seg, "-o", page, "--color-by", "instance", "--budget", str(BUDGET),
                 "--eye", ",".join(map(str, EYE)), "--target", ",".join(map(str, TARGET)), "--up", "0,-1,0"])
            instances, shown = instances_of(seg, BUDGET)
            if case == "broken":
                html = open(page, encoding="utf-8").read()
                # Every draw call of the minified script renamed: the script throws where it would draw.
                spoilt = re.sub(r"\.render\((\w+),(\w+)\)", r".rendr(\1,\2)", html)
                if spoilt == html:
                    sys.exit("view_test: found no render call to spoil in the page")
                open(page, "w", encoding="utf-8").write(spoilt)
                failed = check_page(page, shot, BUDGET, 0, instances, shown)
                if not failed:
                    sys.exit("view_test: the checks passed on a page whose script is broken")
                print("broken page fails as it must:\n  " + "\n  ".join(failed))
                return
            failed = check_page(page, shot, BUDGET, 0, instances, shown)
        if failed:
            sys.exit("view_test: " + "; ".join(failed))
        print("ok")


if __name__ == "__main__":
    main()
