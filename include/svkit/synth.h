#pragma once
/// \file synth.h
/// Synthetic Velodyne HDL-32E frames with exact ground truth: a seeded random
/// scene of analytic primitives (ground plane, walls, boxes, poles, people) and
/// a ray caster that scans it like the real sensor.
///
/// Conventions
/// - Metres, right-handed, +z up. The sensor sits at `SynthLidarParams::
///   sensor_position` (default the origin, as in the real frames of data/),
///   its spin axis is +z; the ground plane of a random scene is the plane
///   z = -SynthSceneParams::sensor_height.
/// - A scene is a list of objects (id = index in `SynthScene::objects`; the
///   ground is object 0 in a random scene) made of primitives (boxes rotated
///   about z, vertical capped cylinders, spheres, horizontal planes).
/// - Laser i (0 = lowest) of `hdl32e_elevations_deg()` scans ring i; rays are
///   cast at `azimuth_steps` equally spaced azimuths per revolution, azimuth
///   0 along +x, counter-clockwise seen from above. Points are stored azimuth
///   step by azimuth step, lowest laser first within a step (rays without a
///   return are left out).
/// - A point lies at sensor + (r + noise) * direction, where r is the exact
///   range of the nearest surface hit in [min_range, max_range] and noise a
///   Gaussian N(0, noise_sigma) along the ray; a noisy range beyond
///   [min_range, max_range] drops the point. With noise_sigma = 0 every point
///   lies on its object's surface up to rounding (|d| <= 1e-9 * range).
/// - Deterministic: the scene is a function of SynthSceneParams (its `seed`),
///   the noise and dropout of SynthLidarParams (its `seed`, hashed per ray, so
///   independent of the scene and of the thread count). The scene draws from
///   std::mt19937_64, the rays from a splitmix64 stream per ray, both through
///   svkit's own conversions (no std::*_distribution), so results are the
///   same with any standard library.
///
/// Ground-truth label file (`write_synth_labels`, `svkit synth lidar --labels`):
/// plain text, one line per point of the written cloud, in the same order:
///     <object id> <class>
/// e.g. `0 ground`, `7 pole`; class is one of ground, wall, box, pole, person.
/// No header line.
///
/// Example
/// \code
///   svkit::SynthSceneParams sp;  sp.seed = 3;
///   svkit::SynthLidarParams lp;  lp.noise_sigma = 0.0;
///   svkit::SynthLidarFrame f = svkit::synth_lidar_frame(sp, lp);
///   // f.cloud.labels[i] is the object id of point i,
///   // f.scene.objects[f.cloud.labels[i]].cls its class,
///   // f.scene.distance_to_surface(p) the exact distance to the true surface.
/// \endcode
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "svkit/metrics.h"
#include "svkit/point_cloud.h"

namespace svkit {

/// Object classes of a synthetic scene. Obstacles (see is_obstacle) are
/// boxes, poles and people; ground and walls are not.
enum class SynthClass : std::uint8_t { Ground = 0, Wall = 1, Box = 2, Pole = 3, Person = 4 };

/// "ground", "wall", "box", "pole", "person".
[[nodiscard]] std::string_view to_string(SynthClass cls);
/// Inverse of to_string; throws InvalidArgument for anything else.
[[nodiscard]] SynthClass parse_synth_class(std::string_view name);
/// Box, Pole, Person: what the sharp-supervoxel flag should mark.
[[nodiscard]] constexpr bool is_obstacle(SynthClass cls) {
  return cls == SynthClass::Box || cls == SynthClass::Pole || cls == SynthClass::Person;
}

/// One analytic surface. Which fields matter depends on `kind`.
struct SynthPrimitive {
  enum class Kind : std::uint8_t {
    Plane,     ///< horizontal plane z = center.z, unbounded
    Box,       ///< box with half extents `half_size`, rotated by `yaw_deg` about z around `center`
    Cylinder,  ///< vertical capped cylinder: axis through center.xy, z in [center.z - half_size.z, center.z + half_size.z], radius
    Sphere,    ///< sphere of `radius` around `center`
  };
  Kind kind = Kind::Plane;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();  ///< Box: half extents; Cylinder: z = half height
  double radius = 0.0;                                  ///< Cylinder, Sphere [m]
  double yaw_deg = 0.0;                                 ///< Box: rotation about +z [deg]
  std::int32_t object = 0;                              ///< owning object id

  /// Exact distance from p to this primitive's surface (not its solid).
  [[nodiscard]] double distance_to_surface(const Eigen::Vector3d& p) const;
  /// Smallest t in [t_min, t_max] with origin + t * dir on the surface
  /// (dir need not be unit; t is in units of |dir|), or nullopt.
  [[nodiscard]] std::optional<double> intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                                double t_min, double t_max) const;
  /// Outward unit normal of the surface at (or nearest to) p.
  [[nodiscard]] Eigen::Vector3d normal_at(const Eigen::Vector3d& p) const;
};

struct SynthObject {
  SynthClass cls = SynthClass::Ground;
  double reflectivity = 0.3;  ///< [0, 1], scales the intensity of its points
};

/// A hit of a ray with a scene.
struct SynthHit {
  double t = 0.0;                ///< ray parameter (range for a unit direction)
  std::int32_t object = -1;      ///< object id
  std::int32_t primitive = -1;   ///< index in SynthScene::primitives
};

struct SynthScene {
  std::vector<SynthObject> objects;        ///< object id = index
  std::vector<SynthPrimitive> primitives;  ///< each names its object

  /// Exact distance from p to the nearest surface of the scene (union of all
  /// primitive surfaces; parts of a primitive hidden inside another one, such
  /// as a box's bottom face on the ground, count as surface too).
  /// +infinity for an empty scene.
  [[nodiscard]] double distance_to_surface(const Eigen::Vector3d& p) const;
  /// Exact distance from p to the surface of object `object` (+inf if it has
  /// no primitive). Throws InvalidArgument when the id is out of range.
  [[nodiscard]] double distance_to_object(const Eigen::Vector3d& p, std::int32_t object) const;
  /// The object whose surface is nearest to p (lowest id on ties), -1 for an
  /// empty scene; `distance`, when given, receives that distance.
  [[nodiscard]] std::int32_t object_at(const Eigen::Vector3d& p, double* distance = nullptr) const;
  /// Nearest hit with t in [t_min, t_max] (lowest primitive index on ties).
  [[nodiscard]] std::optional<SynthHit> intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                                  double t_min, double t_max) const;
  /// Class of each object, by id.
  [[nodiscard]] std::vector<SynthClass> object_classes() const;
  /// Appends an object and returns its id.
  std::int32_t add_object(SynthClass cls, double reflectivity = 0.3);
  /// Throws InvalidArgument on a bad primitive (negative size, unknown
  /// object id, non-finite value).
  void validate() const;
};

/// Random scene parameters. Objects stand on the ground, inside the annulus
/// [clear_radius, extent] around the sensor's foot point (centre distance
/// uniform in range, so objects are denser near the sensor), without overlapping
/// each other (rejection sampling; a scene may hold fewer objects than asked
/// when the space runs out, never more).
struct SynthSceneParams {
  std::uint64_t seed = 1;       ///< scene layout seed
  double sensor_height = 1.84;  ///< sensor above the ground [m], > 0 (nuScenes HDL-32E: about 1.84 m)
  double extent = 30.0;         ///< objects within this horizontal distance of the sensor [m], > clear_radius
  double clear_radius = 3.0;    ///< no object closer than this to the sensor's foot point [m], >= 0
  bool flat = false;            ///< ground plane only (all counts below ignored)
  int walls = 6;                ///< walls: 0.3 m thick, 6-20 m long, 2.5-6 m high boxes, 0..1000
  int boxes = 12;               ///< boxes: 0.5-4.5 m x 0.5-2 m x 0.5-2 m, random yaw, 0..1000
  int poles = 10;               ///< poles: radius 0.05-0.15 m, 3-8 m high cylinders, 0..1000
  int people = 8;               ///< people: body cylinder r 0.17-0.25 m, 1.3-1.55 m + head sphere, 0..1000
  void validate() const;        ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Random scene: object 0 is the ground plane, then walls, boxes, poles and
/// people in this order (so ids are stable for a given seed and counts).
[[nodiscard]] SynthScene random_scene(const SynthSceneParams& params = {});

/// The 32 HDL-32E laser elevations [deg] from the standard calibration
/// (data/calib/32db.yaml), sorted ascending: -30.67 ... +10.67, 1.33 apart.
[[nodiscard]] std::span<const double> hdl32e_elevations_deg();

struct SynthLidarParams {
  std::uint64_t seed = 1;                           ///< noise / dropout seed
  Eigen::Vector3d sensor_position = Eigen::Vector3d::Zero();  ///< [m]
  std::vector<double> elevations_deg;               ///< per laser, ascending; empty = HDL-32E (32 lasers)
  int azimuth_steps = 2170;                         ///< firings per revolution, >= 1 (HDL-32E at 10 Hz: ~2170)
  double azimuth_offset_deg = 0.0;                  ///< azimuth of the first firing [deg]
  double min_range = 1.0;                           ///< returns closer than this are dropped [m], >= 0
  double max_range = 80.0;                          ///< returns farther than this are dropped [m], > min_range
  double noise_sigma = 0.02;                        ///< Gaussian range noise, standard deviation [m], >= 0
  double dropout = 0.0;                             ///< probability that a return is lost, [0, 1)
  void validate() const;                            ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// One synthetic revolution with its ground truth.
struct SynthLidarFrame {
  /// positions, intensity [0, 255] (Lambertian: reflectivity x |cos incidence|),
  /// ring (laser index, 0 = lowest) and labels (= object id of each point);
  /// sensor_origin = the sensor position (written as a PCD file's VIEWPOINT).
  PointCloud cloud;
  std::vector<SynthClass> object_class;  ///< class per object id (same as scene.object_classes())
  SynthScene scene;                      ///< the exact ground truth
  Eigen::Vector3d sensor_position = Eigen::Vector3d::Zero();
  std::vector<double> true_range;        ///< noise-free range of each point [m]
  std::size_t rays = 0;                  ///< rays cast (lasers x azimuth steps)
  std::size_t rays_without_return = 0;   ///< nothing hit within range, or dropped

  /// Class of point i.
  [[nodiscard]] SynthClass point_class(std::size_t i) const { return object_class[static_cast<std::size_t>(cloud.labels[i])]; }
  /// 1 for points on obstacles (is_obstacle), 0 otherwise; one per point.
  [[nodiscard]] std::vector<std::uint8_t> obstacle_flags() const;
};

/// Scans `scene` from `params.sensor_position`. O(rays x primitives).
[[nodiscard]] SynthLidarFrame synth_lidar_frame(const SynthScene& scene, const SynthLidarParams& params = {});
/// random_scene(scene_params) scanned with `lidar_params`. The sensor height is
/// measured from the ground of the random scene, so lidar_params.sensor_position
/// should normally stay at the origin.
[[nodiscard]] SynthLidarFrame synth_lidar_frame(const SynthSceneParams& scene_params,
                                                const SynthLidarParams& lidar_params = {});

/// Writes the label file described above (one `id class` line per point of
/// frame.cloud) through a temporary file + rename.
void write_synth_labels(const std::filesystem::path& path, const SynthLidarFrame& frame);

/// A label file read back.
struct SynthLabels {
  std::vector<std::int32_t> object;  ///< per point
  std::vector<SynthClass> cls;       ///< per point
};
/// Reads a label file; throws FormatError naming the line on a malformed line.
[[nodiscard]] SynthLabels read_synth_labels(const std::filesystem::path& path);

/// surface_accuracy (metrics.h) against the exact surface of a synthetic
/// scene (SynthScene::distance_to_surface).
[[nodiscard]] inline SurfaceAccuracy surface_accuracy(const TriangleMesh& mesh, const SynthScene& scene,
                                                      const SurfaceAccuracyParams& params = {}) {
  return surface_accuracy(
      mesh, [&scene](const Eigen::Vector3d& p) { return scene.distance_to_surface(p); }, params);
}

}  // namespace svkit
