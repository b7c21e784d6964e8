#pragma once
/// \file surface.h
/// The dual mesh of supervoxels (S1 step 5): the supervoxels are Voronoi cells
/// of their centres, so the Delaunay triangulation of the centres is their
/// dual. It is built with CGAL's exact predicates in a 2.5D domain, and a
/// triangle is kept only when its three edges are adjacent supervoxel pairs
/// and none is longer than max_edge.
///
/// Domains
/// - Projection::Spherical (default): the directions from the sensor, i.e.
///   the (azimuth, elevation) domain of a spinning LiDAR, without a seam
///   (CGAL's Delaunay_triangulation_on_sphere_2 over the projections of the
///   centres on a sphere around the sensor). Meshes walls as well as ground.
/// - Projection::Xy: the ground-plane projection of S1 (CGAL's
///   Delaunay_triangulation_2 on x, y). Vertical surfaces collapse there.
///
/// Guarantees of the result: faces are a subset of one planar (or spherical)
/// triangulation, so no edge has more than two faces, no face is repeated and
/// all faces are consistently oriented; faces are oriented so that their
/// normals face the sensor (Spherical: every face; Xy: the orientation that
/// most faces agree with, which keeps it consistent); collinear faces are
/// dropped (exact test). A vertex where two face fans meet only at that
/// vertex (a "bow tie", left when faces between them were rejected) is split
/// by default: every fan but the first gets its own copy of the vertex, so
/// the mesh is a manifold with boundary. Centres that coincide in the domain
/// (the same direction from the sensor, or the same x, y) are merged into the
/// first one (lowest id); later ones get no face. Centres at the sensor have
/// no direction and get no face.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "svkit/supervoxels.h"

namespace svkit {

enum class Projection {
  Spherical,  ///< directions from the sensor (azimuth, elevation), seam-free
  Xy,         ///< ground plane x, y (S1)
};

/// "spherical", "xy"; throws InvalidArgument for anything else.
[[nodiscard]] Projection parse_projection(std::string_view name);
[[nodiscard]] std::string_view to_string(Projection projection);

struct SurfaceParams {
  Projection projection = Projection::Spherical;
  double max_edge = 3.5;  ///< longest edge kept [m], > 0 (S1: 2 x seed size; 3.5 bridges the ring gaps of an HDL-32E at 1.8 m on the ground to 15 m)
  bool split_nonmanifold_vertices = true;  ///< split bow-tie vertices (else: leave them)
  /// With normals given: a face is dropped when its normal deviates more than
  /// this from the normal of any of its corners [degrees], in [0, 180]; 180
  /// disables the test. Such faces cut across a corner (ground to a box side)
  /// instead of lying on one surface. 68 chosen by measurement (doc/mesh.md).
  double max_normal_deviation_deg = 68.0;
  /// With normals given: an edge between supervoxels whose voxels do not
  /// touch must lie on their tangent planes: each centre within
  /// plane_tolerance + |d| sin(plane_slope_deg) of the other's plane (d = the
  /// edge) [m], >= 0; 0 disables the test (the reliable distance of the
  /// adjacency alone decides). Corners whose normal is a guess
  /// (`surface_normal` 0) are not judged; between two of them the reliable
  /// distance decides. Bridges the gaps between scan rings on one surface
  /// (also pairs beyond the reliable distance); a depth jump (a pole before a
  /// wall, a box before a wall) runs along a normal and is not bridged.
  double plane_tolerance = 0.1;
  double plane_slope_deg = 45.0;  ///< see plane_tolerance [degrees], [0, 90]
  /// Two corners that are both scan lines (no measured normal) and not
  /// adjacent still make an edge when their directions from the sensor
  /// differ in elevation by at most this [degrees], [0, 90]; 0 disables it.
  /// Neighbouring rings of a spinning sensor (HDL-32E: 1.33 degrees apart)
  /// are that close in angle at any range, however far apart on the ground.
  double scan_line_gap_deg = 2.0;
  /// Edge flips for face shape: two faces sharing an edge whose worse 3D
  /// aspect ratio (longest edge / shortest altitude) exceeds this are
  /// replaced by the other diagonal's two faces when that lowers the worse
  /// ratio and the quadrilateral is convex in the domain (so the faces stay a
  /// triangulation) [ratio], >= 1; infinity disables flips.
  double flip_aspect_ratio = 3.0;
  /// Faces whose 3D aspect ratio is still above this after the flips are
  /// dropped [ratio], >= 1; infinity keeps them.
  double max_aspect_ratio = std::numeric_limits<double>::infinity();
  void validate() const;                   ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct DualTriangulation {
  /// Triangles, corners counter-clockwise seen from the sensor. A corner < the
  /// number of centres is a supervoxel id; corner centres.size() + j is the
  /// copy of supervoxel `split_sources[j]` made when splitting a bow tie.
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::uint32_t> split_sources;
  std::size_t delaunay_faces = 0;         ///< faces of the Delaunay triangulation (solid ones)
  std::size_t rejected_not_adjacent = 0;  ///< Delaunay faces with an edge that is no adjacent pair
  std::size_t rejected_long_edge = 0;     ///< ... with all edges adjacent but one longer than max_edge
  std::size_t rejected_degenerate = 0;    ///< ... kept so far but collinear in 3D (or nearly: height over the longest edge < 1e-9 x its length)
  std::size_t rejected_normal = 0;        ///< ... kept so far but deviating from a corner's normal
  std::size_t rejected_aspect = 0;        ///< ... kept so far but above max_aspect_ratio
  std::size_t flips = 0;                  ///< edges flipped for face shape (before the tests above)
  std::size_t plane_edges = 0;            ///< edges of kept faces (once per face) that are no adjacent pair, accepted by plane_tolerance
  std::size_t merged_centres = 0;         ///< centres that coincide in the domain with an earlier one
  std::size_t centres_at_sensor = 0;      ///< centres at the sensor position
  std::size_t nonmanifold_vertices = 0;   ///< bow-tie vertices found (split or not)
  /// The counts above from delaunay_faces to centres_at_sensor as a JSON
  /// object (field name -> value), as the mesh report's "triangulation" block.
  [[nodiscard]] std::string counts_json() const;
};

/// Triangulates `centres` (one per supervoxel) and keeps the triangles whose
/// edges are in `adjacency` (same indexing) and no longer than max_edge.
/// O(S log S). Deterministic: the triangulation does not depend on the insertion
/// order (symbolic perturbation), and the faces come in a canonical order.
/// `sensor` [m] is the centre of the spherical domain, and faces face it.
/// `normals` (one unit normal per centre, or empty) feed the corner-normal
/// test of max_normal_deviation_deg and the plane test of plane_tolerance.
/// `surface_normal` (one flag per centre, or empty = all 1): 0 marks a
/// normal that is a guess (a supervoxel of a single scan line, whose points
/// span no surface); such corners are left out of both tests.
[[nodiscard]] DualTriangulation triangulate_dual(std::span<const Eigen::Vector3d> centres,
                                                 const SupervoxelAdjacency& adjacency, const Eigen::Vector3d& sensor,
                                                 const SurfaceParams& params = {},
                                                 std::span<const Eigen::Vector3f> normals = {},
                                                 std::span<const std::uint8_t> surface_normal = {});

}  // namespace svkit
