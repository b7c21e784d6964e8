#pragma once
/// \file synth_bin.h
/// Synthetic piles of stacked workpieces (tee pipes, elbows) on a table, seen
/// from above by a structured-light depth camera, with exact ground truth:
/// per-point instance labels, per-part poses, visible fractions and the part
/// template. The segmentation (S2) and localisation benchmarks score against it.
///
/// Conventions
/// - Millimetres, right-handed. The table is the plane z = 0, +z up; the
///   camera looks down (-z) from `camera_height` above the table centre.
/// - A part's template frame: the part model as `synth_bin_template` returns
///   it (origin at its bounding-box centre). poses[k-1] maps template
///   coordinates of part k into the scene.
/// - Labels: 0 = table / background (and points not on a part, e.g. noise),
///   k = 1..parts for the part instances, numbered in placement order.
/// - Deterministic in `seed` (std::mt19937_64 through svkit's own
///   conversions, per-pixel streams for the sensor noise), so identical for
///   any thread count and standard library.
/// - Parts: a reducing tee 42.4 x 33.7 mm (130 mm run, branch end 62 mm from
///   the run axis) or a 90 degree elbow (OD 33.7 mm, bend radius 50 mm, 15 mm
///   straight ends), closed solids. Each part is dropped onto the pile (exact
///   BVH sweeps against the table and the parts placed before), slid towards
///   the pile centre and dropped again: parts touch but do not interpenetrate.
/// - Camera: pinhole, organised image, ray cast against the part meshes;
///   depth noise sigma = depth_noise x (z / camera_height)^2; returns lost at
///   grazing incidence (|cos| < 0.12, ramp to 0.30), in the shadow of a
///   projector 75 mm along +x, and 0.2% at random; adhesion bridges across
///   gaps of up to 2 x adhesion pixels between two parts and flying pixels
///   along occluding edges, all labelled 0. doc/synth_bin.md has the details
///   and measured figures.
/// - Cost: 640 x 480 with 14 tees ~0.3 s placement + ~0.5 s image on a
///   loaded 2-core machine.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "svkit/mesh.h"
#include "svkit/point_cloud.h"

namespace svkit {

enum class BinPart : std::uint8_t { Tee = 0, Elbow = 1 };
[[nodiscard]] std::string_view to_string(BinPart part);        ///< "tee", "elbow"
[[nodiscard]] BinPart parse_bin_part(std::string_view name);    ///< throws InvalidArgument

struct SynthBinParams {
  std::uint64_t seed = 1;
  BinPart part = BinPart::Tee;
  int parts = 10;                 ///< parts in the pile, >= 1 (S2 piles: 8-14)
  double camera_height = 700.0;   ///< [mm] above the table, > 0
  int image_width = 640;          ///< depth image size [pixels], >= 8
  int image_height = 480;
  double fov_deg = 58.0;          ///< horizontal field of view [deg], (0, 170)
  double depth_noise = 0.5;       ///< Gaussian depth noise, sigma [mm] at the table, in [0, camera_height]
  double adhesion = 1.0;          ///< scale of the bridging "adhesion" points between touching parts, [0, 10] (0 = none):
                                  ///< gaps up to 2 x adhesion pixels wide are bridged
  double flying_pixels = 0.3;     ///< probability that a table pixel at a part's edge is a flying pixel, [0, 1]
  double pile_density = 1.0;      ///< pile area shrinks as this grows (more stacking), (0, 10]
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// The part model: a triangle mesh (closed, consistently outward, genus 0)
/// in the template frame, and a dense sample of its surface with normals
/// (about one point per mm^2). `svkit synth bin --template` writes the mesh
/// (PLY with vertex normals), `--template-cloud` the sample.
struct BinTemplate {
  BinPart part = BinPart::Tee;
  TriangleMesh mesh;
  PointCloud cloud;  ///< surface samples with normals
  double size = 0.0; ///< bounding-box diagonal [mm]
  /// Rigid motions of the template frame that map the part onto itself
  /// (identity first); a pose error is the minimum over these. Two for both
  /// parts: the tee's half turn about its branch axis (template y), the
  /// elbow's half turn about the bisector of its bend (x = y, z = 0). (Their
  /// symmetry group C2v has 4 elements, but two are mirror reflections.)
  std::vector<Eigen::Matrix4d> symmetries;
};
[[nodiscard]] BinTemplate synth_bin_template(BinPart part);

struct SynthBinScene {
  /// Organised image_width x image_height cloud (pixels without a return are
  /// left out, file_index/width/height keep the layout), labels per point;
  /// sensor_origin = the camera (written as a PCD file's VIEWPOINT).
  PointCloud cloud;
  std::vector<Eigen::Matrix4d> poses;     ///< poses[k-1]: template -> scene of part k
  std::vector<double> visible_fraction;   ///< share of part k's surface seen by the camera
  std::vector<std::size_t> part_points;   ///< points labelled k
  std::size_t adhesion_points = 0;        ///< bridging points added (labelled 0)
  std::size_t flying_points = 0;          ///< flying pixels at part/table edges (labelled 0)
  double placement_ms = 0.0;              ///< wall time of the pile placement (not part of the result proper)
  double camera_ms = 0.0;                 ///< wall time of the depth image: ray casting, dropouts, adhesion
  BinTemplate part_template;
};
[[nodiscard]] SynthBinScene synth_bin(const SynthBinParams& params = {});

/// Pose error of `estimate` against `truth` modulo the template's symmetries:
/// rotation angle [deg] and translation of the template origin [mm] of the
/// best symmetric alternative.
struct PoseError {
  double rotation_deg = 0.0;
  double translation = 0.0;
};
[[nodiscard]] PoseError pose_error(const Eigen::Matrix4d& estimate, const Eigen::Matrix4d& truth,
                                   const std::vector<Eigen::Matrix4d>& symmetries);

/// poses.json of `svkit synth bin`: {"part": "tee", "units": "mm",
/// "parts": [{"label": k, "pose": [[4x4 row-major]], "visible_fraction": f, "points": n}, ...]}.
void write_bin_poses(const std::filesystem::path& path, const SynthBinScene& scene);

/// A poses.json read back.
struct BinPoses {
  BinPart part = BinPart::Tee;
  std::vector<std::int32_t> labels;        ///< per part
  std::vector<Eigen::Matrix4d> poses;      ///< template -> scene
  std::vector<double> visible_fraction;
  std::vector<std::size_t> points;
};
/// Throws IoError / FormatError.
[[nodiscard]] BinPoses read_bin_poses(const std::filesystem::path& path);

}  // namespace svkit
