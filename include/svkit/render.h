#pragma once
/// \file render.h
/// A small software renderer for pictures of svkit's own output (docs,
/// reports, eyeballing a mesh or a labelled cloud): z-buffered triangles with
/// Lambert shading and vertex colours, an optional wireframe, points coloured
/// by an attribute (ids, scalars, normals) with a legend or colour bar, a
/// default camera that suits the input (a LiDAR frame or an object), and PNG
/// (own encoder) or JPEG (libjpeg) files. Deterministic (no threads, fixed
/// arithmetic order): the same input gives the same bytes.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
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
  /// bird's-eye oblique view of the bounding box of what is drawn (the
  /// mesh's faces and the points), looking down at 50 deg from the
  /// south-west so that the whole box is in view. A LiDAR frame (see
  /// `lidar_min_extent`) gets the same view of the disc of diameter
  /// `lidar_view` around the sensor instead of the whole box.
  std::optional<Eigen::Vector3d> eye, target;
  /// Sensor position for the LiDAR-frame rule of the default camera; unset = the origin.
  std::optional<Eigen::Vector3d> sensor;
  /// LiDAR-frame rule: the drawn geometry is a LiDAR frame when the sensor's
  /// x, y lie inside its bounding box, the sensor's z lies within
  /// `lidar_view` / 2 of the box's z range, and the box's larger horizontal
  /// side is at least this [input units], > 0. Objects and tabletop scenes
  /// (sensor outside the box, or a box of a few metres) keep the box view.
  double lidar_min_extent = 30.0;
  /// LiDAR frames: diameter of the disc around the sensor (in x, y, as high
  /// as the points over it reach) that the default camera frames [input units], > 0.
  double lidar_view = 40.0;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< world direction that is up in the picture
  double fov_deg = 40.0;          ///< vertical field of view [deg], (0, 170)
  bool orthographic = false;      ///< parallel projection instead of perspective
  double ortho_height = 0.0;      ///< orthographic: world height of the view [input units]; 0 = fit the box
  Rgb background{255, 255, 255};
  Rgb mesh_color{200, 200, 200};  ///< used when the mesh has no vertex colours
  double ambient = 0.3;           ///< share of light that ignores the surface orientation, [0, 1]
  /// Direction towards the light (world); zero = from above-left behind the camera.
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
  /// Each pixel of a face takes the colour of its nearest corner instead of
  /// a blend of the three, so per-vertex ids (supervoxels) show as patches.
  bool nearest_vertex_color = false;
  bool wireframe = false;         ///< darken triangle edges
  Rgb wire_color{60, 60, 60};
  double wire_width_px = 0.8;     ///< edge line half-width [px of the final image], > 0
  Rgb point_color{20, 90, 200};   ///< overlay points without their own colour
  int point_size_px = 3;          ///< side of the square drawn per point [px], 1..64
  /// Points up to this share of their depth behind a surface still show, so
  /// points on a surface are drawn over it; negative = the surface wins
  /// (a template drawn at a pose over the scene's points), [-0.1, 0.1].
  double point_depth_bias = 0.005;
  int supersample = 2;            ///< render at k x k samples per pixel and average, 1..4
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// The camera a render used (after defaults were filled in).
struct RenderCamera {
  Eigen::Vector3d eye = Eigen::Vector3d::Zero(), target = Eigen::Vector3d::Zero();
  bool lidar_frame = false;  ///< the default camera took the LiDAR-frame view
};
/// The default camera for `box` (see RenderParams::eye): the whole box in view.
[[nodiscard]] RenderCamera default_camera(const BoundingBox& box, const RenderParams& params = {});
/// The default camera for `points`: the LiDAR-frame view when the rule of
/// RenderParams::lidar_min_extent holds, else default_camera(bounding_box(points)).
[[nodiscard]] RenderCamera default_camera(std::span<const Eigen::Vector3d> points, const RenderParams& params = {});

// ---- colours -------------------------------------------------------------------

/// What points (or mesh vertices) are coloured by.
enum class ColorBy {
  Auto,        ///< their own colours when they have them, else one colour
  Label,       ///< integer vertex property `label`; negative = no label (grey)
  Instance,    ///< `label` as svkit segment writes it: 0 and negative = background (grey)
  Supervoxel,  ///< integer `supervoxel_id` (svkit mesh); negative = in no supervoxel (grey)
  Rgb,         ///< their own colours
  Intensity,   ///< scalar `intensity`, with a colour bar
  Height,      ///< z, with a colour bar
  Sharp,       ///< 0/1 `sharp` flag: red sharp, grey not
  Normal,      ///< unit normal as colour, (n + 1) / 2 -> r, g, b
};
/// "auto", "label", "instance", "supervoxel", "rgb", "intensity", "height",
/// "sharp", "normal"; throws InvalidArgument naming the choices otherwise.
[[nodiscard]] ColorBy parse_color_by(std::string_view name);
[[nodiscard]] std::string_view to_string(ColorBy by);

/// Distinct colour per id: hue steps of the golden angle (137.5 deg) with
/// alternating brightness, so consecutive ids differ clearly; deterministic.
/// (svkit segment colours its instances 1..n with it.)
[[nodiscard]] Rgb id_color(std::int64_t id);
/// Colour of t on the viridis scale, t clamped to [0, 1] (0 dark blue, 1 yellow).
[[nodiscard]] Rgb scalar_color(double t);

/// One line of a legend: a colour swatch (or none) and its text.
struct LegendEntry {
  std::optional<Rgb> swatch;
  std::string text;
};

/// What a picture's colours mean; draw_legend draws it.
struct Legend {
  std::string title;  ///< first line, e.g. "instance (7 ids)" or "height z"; empty = no legend
  /// Ids in ascending order (up to ColorParams::legend_entries, then a line
  /// counting the rest), then the colour of points without an id.
  std::vector<LegendEntry> entries;
  bool bar = false;   ///< scalars: a colour bar from `min` (left) to `max` (right)
  double min = 0.0, max = 0.0;
};

struct ColorParams {
  ColorBy by = ColorBy::Auto;
  int legend_entries = 12;  ///< ids listed in the legend [count], 0..256; the rest are counted
  /// Scalars: share of the values left below (and above) the colour bar's
  /// range, so a few outliers do not flatten the scale, [0, 0.5).
  double clip_share = 0.01;
  Rgb none_color{150, 150, 150};  ///< points with no id (background, no supervoxel)
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (`by` by name), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Per-vertex colours and their legend.
struct Coloring {
  std::vector<Rgb> colors;  ///< one per vertex; empty = the renderer's default colour
  Legend legend;
};

/// Colours the vertices of `mesh` (a point cloud is a mesh without faces,
/// see point_mesh) by `params.by`, from: vertex colours (rgb), vertex normals
/// (normal), z (height), and the vertex properties `label` (label, instance),
/// `supervoxel_id`, `intensity` and `sharp`. Ids are listed in ascending
/// order with their point counts. Throws InvalidArgument naming the missing
/// attribute and what the mesh has.
[[nodiscard]] Coloring color_vertices(const TriangleMesh& mesh, const ColorParams& params = {});

/// `cloud` as a mesh without faces, as read_mesh gives a PLY cloud:
/// positions, colours, normals, and the vertex properties `label` (Int32)
/// and `intensity` (Float32) when the cloud has them.
[[nodiscard]] TriangleMesh point_mesh(const PointCloud& cloud);

/// Draws `legend` in the top-left corner of `image` (a white panel with
/// swatches or a colour bar, text in a built-in 5 x 7 pixel font scaled with
/// the image height). Nothing happens when the title is empty.
void draw_legend(Image& image, const Legend& legend);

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

/// JPEG file bytes (baseline, 4:2:0, libjpeg); `quality` 1..100. Throws
/// InvalidArgument for an empty or inconsistent image or a bad quality.
[[nodiscard]] std::string encode_jpeg(const Image& image, int quality = 90);

enum class ImageFormat { Png, Jpeg };
/// From the extension, case-insensitive: .png, .jpg, .jpeg. Throws
/// InvalidArgument naming the supported extensions otherwise.
[[nodiscard]] ImageFormat image_format(const std::filesystem::path& path);
/// PNG or JPEG by the extension (image_format), through a temporary file +
/// rename; `jpeg_quality` 1..100 is used for JPEG only.
void write_image(const std::filesystem::path& path, const Image& image, int jpeg_quality = 90);

}  // namespace svkit
