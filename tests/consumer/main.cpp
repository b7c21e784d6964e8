// Consumer of an installed svkit: voxelizes a synthetic grid (known answer)
// and, when given a file, reads it and voxelizes it too.
//   app [FILE VOXEL_SIZE]
// Prints "synthetic N" and, with a file, "file POINTS VOXELS".
#include <cstdlib>
#include <exception>
#include <iostream>
#include <vector>

#include <svkit/error.h>
#include <svkit/io.h>
#include <svkit/point_cloud.h>
#include <svkit/voxel_grid.h>

int main(int argc, char** argv) {
  try {
    // 10 x 10 x 10 points 1 apart, voxels of 2: 5 x 5 x 5 occupied voxels.
    std::vector<Eigen::Vector3d> grid;
    for (int x = 0; x < 10; ++x)
      for (int y = 0; y < 10; ++y)
        for (int z = 0; z < 10; ++z) grid.emplace_back(x + 0.5, y + 0.5, z + 0.5);
    svkit::VoxelGridParams params;
    params.voxel_size = 2.0;
    std::cout << "synthetic " << svkit::voxel_grid(grid, params).size() << "\n";

    if (argc == 3) {
      const svkit::PointCloud cloud = svkit::read_point_cloud(argv[1]);
      params.voxel_size = std::atof(argv[2]);
      std::cout << "file " << cloud.size() << " " << svkit::voxel_grid(cloud.positions, params).size() << "\n";
    }
  } catch (const svkit::Error& e) {
    std::cerr << "svkit error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
