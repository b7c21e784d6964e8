"""Mesh one LiDAR frame and look at it.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/mesh_frame.py data/lidar/251370668.pcd out/frame.ply

Writes the mesh `svkit mesh` writes for the frame, prints its figures, and
shows it in Open3D when Open3D is importable (Debian: python3-open3d) and
SVKIT_SHOW=1.
"""
import os
import sys

import numpy as np

import svkit


def main(frame_path, mesh_path):
    cloud = svkit.read_point_cloud(frame_path)
    r = svkit.reconstruct_lidar_frame(cloud, sensor=cloud.sensor_origin or (0, 0, 0), voxel_size=0.2, seed_size=1.0)
    svkit.write_mesh(mesh_path, r.mesh)
    report = r.to_dict()
    ground = np.count_nonzero(r.point_class == 1)
    print(f"{frame_path}: {report['points']} points -> {report['supervoxels']} supervoxels, "
          f"{report['faces']} faces ({report['sharp_supervoxels']} sharp); {ground} ground points")
    print(f"wrote {mesh_path}")
    if os.environ.get("SVKIT_SHOW") == "1":
        import open3d

        mesh = open3d.geometry.TriangleMesh(open3d.utility.Vector3dVector(r.mesh.vertices),
                                            open3d.utility.Vector3iVector(r.mesh.faces.astype(np.int32)))
        mesh.vertex_colors = open3d.utility.Vector3dVector(r.mesh.vertex_colors / 255.0)
        open3d.visualization.draw_geometries([mesh])


if __name__ == "__main__":
    main(*sys.argv[1:3])
