"""svkit: LiDAR surface reconstruction, instance segmentation and registration
over numpy arrays.

The functions and their keyword parameters carry the names of the C++ API
(include/svkit/*.h); doc/python.md is the reference. Every function that takes
points accepts a PointCloud or an (N, 3) float32 / float64 array; arrays
returned from results are views of the result's memory.

    import svkit
    cloud = svkit.read_point_cloud("data/lidar/251370668.pcd")
    r = svkit.reconstruct_lidar_frame(cloud, voxel_size=0.2, seed_size=1.0)
    svkit.write_mesh("out/frame.ply", r.mesh)
"""
from ._svkit import *  # noqa: F401,F403
from ._svkit import (  # noqa: F401  (names the star import leaves out)
    Error, InvalidArgument, IoError, FormatError, AlgorithmError, Cancelled, _points_copied,
)

__all__ = [n for n in dir() if not n.startswith("_")]


def to_file_order(cloud, values, missing=0):
    """Spreads one value per stored point of `cloud` to one value per point of
    the file it was read from (file order; NaN points of the file get
    `missing`), as the CLI writes per-point files (svkit segment --labels,
    svkit mesh --supervoxels). Returns a new array."""
    import numpy

    values = numpy.asarray(values)
    if values.shape[:1] != (len(cloud),):
        raise InvalidArgument(f"to_file_order: {len(cloud)} values needed, got {values.shape[:1]}")
    out = numpy.full((cloud.file_points,) + values.shape[1:], missing, dtype=values.dtype)
    index = cloud.file_index
    if len(index) == 0:
        out[: len(values)] = values
    else:
        out[index] = values
    return out
