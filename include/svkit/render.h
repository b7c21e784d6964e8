#pragma once
/// \file render.h
/// A small software renderer for pictures of svkit's own output (docs,
/// reports, eyeballing a mesh): z-buffered triangles with Lambert shading and
/// vertex colours, an optional wireframe, an optional point overlay, and a
/// PNG writer that needs no image library. Deterministic (no threads, fixed
/// arithmetic order): the same input gives the same bytes.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/mesh.h"
#include "svkit/point_cloud.h"

namespace svkit {

/// 8-bit RGB image, rows top to bottom, 3 bytes per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  [[nodiscard]] Rgb pixel(int x, int y) const {
    const auto i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x));
    return Rgb{rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

struct RenderParams {
  int width = 1600;    ///< image width [px], 1..16384
  int height = 1000;   ///< image height [px], 1..16384
  /// Camera position and the point it looks at; unset = the default
  /// bird's-eye oblique view of the bounding box of the mesh (or of the
  /// points when the mesh is empty), looking down at 50 deg from the
  /// south-west so that the whole box is in view.
  std::optional<Eigen::Vector3d> eye, target;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< world direction that is up in the picture
  double fov_deg = 40.0;          ///< vertical field of view [deg], (0, 170)
  bool orthographic = false;      ///< parallel projection instead of perspective
  double ortho_height = 0.0;      ///< orthographic: world height of the view [input units]; 0 = fit the box
  Rgb background{255, 255, 255};
  Rgb mesh_color{200, 200, 200};  ///< used when the mesh has no vertex colours
  double ambient = 0.3;           ///< share of light that ignores the surface orientation, [0, 1]
  /// Direction towards the light (world); zero = from above-left behind the camera.
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
  bool wireframe = false;         ///< darken triangle edges
  Rgb wire_color{60, 60, 60};
  double wire_width_px = 0.8;     ///< edge line half-width [px of the final image], > 0
  Rgb point_color{20, 90, 200};   ///< overlay points without their own colour
  int point_size_px = 2;          ///< side of the square drawn per point [px], >= 1
  int supersample = 2;            ///< render at k x k samples per pixel and average, 1..4
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// The camera a render used (after defaults were filled in).
struct RenderCamera {
  Eigen::Vector3d eye = Eigen::Vector3d::Zero(), target = Eigen::Vector3d::Zero();
};
/// The default camera for `box` (see RenderParams::eye).
[[nodiscard]] RenderCamera default_camera(const BoundingBox& box, const RenderParams& params = {});

/// Renders the mesh and, optionally, points on top (depth-tested against the
/// surface, with a small bias so points on it stay visible). `point_colors`
/// is empty or one per point. Faces are two-sided. Throws InvalidArgument on
/// bad parameters or face indices; `camera`, when given, receives the camera used.
[[nodiscard]] Image render_mesh(const TriangleMesh& mesh, const RenderParams& params = {},
                                std::span<const Eigen::Vector3d> points = {}, std::span<const Rgb> point_colors = {},
                                RenderCamera* camera = nullptr);

/// PNG file bytes (8-bit RGB, zlib stream with fixed-Huffman deflate and
/// per-row filters). Throws InvalidArgument for an empty or inconsistent image.
[[nodiscard]] std::string encode_png(const Image& image);
/// encode_png written through a temporary file + rename.
void write_png(const std::filesystem::path& path, const Image& image);

}  // namespace svkit
