# Hostile point sets for every command: written as ascii PCD (x y z intensity).
import numpy as np, sys, os
out = sys.argv[1]
rng = np.random.default_rng(1)
def write(name, p):
    p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
    n = len(p)
    with open(os.path.join(out, name + '.pcd'), 'w') as f:
        f.write("VERSION 0.7\nFIELDS x y z intensity\nSIZE 8 8 8 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
                f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n")
        for q in p: f.write("%r %r %r 1\n" % (q[0], q[1], q[2]))
write('p0', np.zeros((0, 3)))
write('p1', [[5, 1, 0]])
write('p2', [[5, 1, 0], [5, 2, 0]])
write('p3', [[5, 1, 0], [5, 2, 0], [6, 1, 0.5]])
write('identical', np.tile([[5.0, 1.0, -1.0]], (1000, 1)))
t = np.linspace(0, 10, 2000)
write('collinear', np.c_[3 + t, 1 + 0.5 * t, -1.5 + 0 * t])
g = rng.uniform(-10, 10, (5000, 2))
write('coplanar_h', np.c_[g, np.full(5000, -1.8)])
write('coplanar_v', np.c_[np.full(5000, 6.0), g])
xx, yy = np.meshgrid(np.arange(-10, 10, 0.25), np.arange(-10, 10, 0.25))
write('grid', np.c_[xx.ravel(), yy.ravel(), np.full(xx.size, -1.8)])
# a real frame far from the origin, and scaled to 1e-6
def frame():
    b = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'data', 'lidar', '251370668.pcd'), 'rb').read()
    i = b.index(b'DATA binary\n') + 12
    return np.frombuffer(b[i:i + 16 * 69088], dtype='<f4').reshape(-1, 4)[:, :3].astype(np.float64)
F = frame()
write('offset_1e6', F + np.array([1e6, 2e6, 100.0]))
write('scale_1e-6', F * 1e-6)
