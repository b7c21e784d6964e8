#!/usr/bin/python3
"""Open3D's documented global-registration recipe on the LiDAR sequence pairs
of bench/register_pairs.cpp, as the peer of `register_clouds` in the same run.

Optional: needs Debian's python3-open3d (0.16) for /usr/bin/python3; never a
dependency of svkit. The recipe (Open3D's "Global registration" tutorial):
voxel 0.3, normals (radius 2 x voxel, 30 neighbours), FPFH (radius 5 x voxel,
100 neighbours), RANSAC on feature matches (distance 1.5 x voxel, edge-length
0.9 and distance checkers, 100,000 iterations, confidence 0.999), then
point-to-plane ICP on the full clouds (distance 0.4 x voxel, normals radius
2 x voxel).

    /usr/bin/python3 bench/open3d_register_pairs.py [--data DIR] [--max-gap G]
                     [--svkit build/bench/register_pairs] [--threads T]

With --svkit, runs that program first on the same pairs (same --data,
--max-gap, --threads) and prints both tables and the per-group ratios of the
median times. Pairs: source = the later frame, target = the earlier; truth =
inverse(P_I) * P_J from poses/I.txt (top three rows of the 4x4, row-major).
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np
import open3d as o3d


def read_pose(path):
    v = np.loadtxt(path).reshape(-1)[:12]
    p = np.eye(4)
    p[:3, :] = v.reshape(3, 4)
    return p


def pose_error(est, truth):
    d = np.linalg.inv(truth) @ est
    t = np.linalg.norm(est[:3, 3] - truth[:3, 3])
    c = (np.trace(d[:3, :3]) - 1.0) / 2.0
    return t, np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def prepare(cloud, voxel):
    down = cloud.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, fpfh


def register(src, tgt, voxel):
    reg = o3d.pipelines.registration
    s_down, s_fpfh = prepare(src, voxel)
    t_down, t_fpfh = prepare(tgt, voxel)
    dist = 1.5 * voxel
    coarse = reg.registration_ransac_based_on_feature_matching(
        s_down, t_down, s_fpfh, t_fpfh, True, dist,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    src_n = o3d.geometry.PointCloud(src)
    tgt_n = o3d.geometry.PointCloud(tgt)
    for c in (src_n, tgt_n):
        c.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fine = reg.registration_icp(src_n, tgt_n, 0.4 * voxel, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    return fine


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="../shared/data/nuscenes_seq")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--max-gap", type=int, default=2)
    ap.add_argument("--voxel", type=float, default=0.3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--svkit", default="")
    a = ap.parse_args()
    if a.svkit:
        sys.stdout.flush()
        subprocess.run([a.svkit, "--data", a.data, "--frames", str(a.frames), "--max-gap", str(a.max_gap),
                        "--threads", str(a.threads)], check=True)
        print()
    o3d.utility.random.seed(1)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    clouds = [o3d.io.read_point_cloud(os.path.join(a.data, "clouds", f"{i}.pcd")) for i in range(a.frames)]
    poses = [read_pose(os.path.join(a.data, "poses", f"{i}.txt")) for i in range(a.frames)]
    print(f"Open3D {o3d.__version__} (voxel {a.voxel})")
    print("pair   gap  trans_cm  rot_deg      ms  fitness  rmse_cm")
    groups = {}
    for gap in range(1, a.max_gap + 1):
        for i in range(a.frames - gap):
            j = i + gap
            truth = np.linalg.inv(poses[i]) @ poses[j]
            t0 = time.perf_counter()
            r = register(clouds[j], clouds[i], a.voxel)
            ms = 1000.0 * (time.perf_counter() - t0)
            cm, deg = pose_error(r.transformation, truth)
            cm *= 100.0
            print(f"{i:2d}-{j:<2d}  {gap:3d}  {cm:8.2f}  {deg:7.3f}  {ms:6.0f}  {r.fitness:7.3f}  {100 * r.inlier_rmse:7.2f}")
            row = (cm, deg, ms)
            if gap == 1:
                groups.setdefault("consecutive, even start (tuned)" if i % 2 == 0 else
                                  "consecutive, odd start (reported)", []).append(row)
                groups.setdefault("consecutive, all", []).append(row)
            else:
                groups.setdefault(f"gap {gap}", []).append(row)
    print("\ngroup                                pairs  median_cm  max_cm  median_deg  max_deg  median_ms")
    for name in sorted(groups):
        v = groups[name]
        cm = [x[0] for x in v]
        deg = [x[1] for x in v]
        ms = [x[2] for x in v]
        print(f"{name:<36s} {len(v):5d}  {statistics.median(cm):9.2f}  {max(cm):6.2f}  "
              f"{statistics.median(deg):10.3f}  {max(deg):7.3f}  {statistics.median(ms):9.0f}")


if __name__ == "__main__":
    main()
