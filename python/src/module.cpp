// svkit._svkit: the Python bindings of the svkit library (pybind11). The
// Python package svkit (python/svkit/__init__.py) re-exports everything.
//
// Conventions of every binding:
// - Points: a PointCloud or an (N, 3) float32 / float64 array. Functions on
//   positions only (voxel_grid, estimate_normals, the outlier filters,
//   fit_plane_ransac) read a C-contiguous float64 array in place; everything
//   else builds a PointCloud, whose positions are a std::vector: a copy.
// - Arrays a result returns are views of the result's memory.
// - Parameters: keyword arguments named like the C++ fields (params.h), plus
//   threads= (ThreadLimit) and, on the long stages, progress=.
// - The GIL is released while svkit computes.
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "arrays.h"
#include "params.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/parallel.h"
#include "svkit/pcap.h"
#include "svkit/progress.h"
#include "svkit/topology.h"

namespace svkit::python {

/// synth_lidar_frame's parameters: the scene and the scan, one seed for both
/// (as `svkit synth lidar --seed`).
struct SynthFrameParams {
  std::uint64_t seed = 1;
  SynthSceneParams scene;
  SynthLidarParams lidar;
  void validate() const {
    scene.validate();
    lidar.validate();
  }
};
template <class V>
void visit_fields(SynthFrameParams& p, V&& v) {
  v("seed", p.seed, "seed of the scene layout and of the range noise (sets scene.seed and lidar.seed)");
  v("scene", p.scene, "the random scene");
  v("lidar", p.lidar, "the scan");
}

namespace {

// ---------------------------------------------------------------------------
// Exceptions: svkit.Error and its kinds, with the C++ message.
PyObject* g_error = nullptr;
PyObject* g_invalid = nullptr;
PyObject* g_io = nullptr;
PyObject* g_format = nullptr;
PyObject* g_algorithm = nullptr;
PyObject* g_cancelled = nullptr;

PyObject* new_exception(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  const std::string full = std::string("svkit.") + name;
  PyObject* e = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases.ptr(), nullptr);
  if (!e) throw py::error_already_set();
  m.attr(name) = py::handle(e);
  return e;
}

void register_exceptions(py::module_& m) {
  g_error = new_exception(m, "Error", py::make_tuple(py::handle(PyExc_Exception)), "Base of all svkit errors.");
  g_invalid = new_exception(m, "InvalidArgument", py::make_tuple(py::handle(g_error), py::handle(PyExc_ValueError)),
                            "A parameter is out of its documented range, or arguments do not fit.");
  g_io = new_exception(m, "IoError", py::make_tuple(py::handle(g_error), py::handle(PyExc_OSError)),
                       "A file cannot be opened, read or written.");
  g_format = new_exception(m, "FormatError", py::make_tuple(py::handle(g_io)),
                           "A file was read but its content is malformed.");
  g_algorithm = new_exception(m, "AlgorithmError", py::make_tuple(py::handle(g_error), py::handle(PyExc_RuntimeError)),
                              "An algorithm could not produce a result it must produce.");
  g_cancelled = new_exception(m, "Cancelled", py::make_tuple(py::handle(g_error)),
                              "The progress callback returned False.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Cancelled& e) {
      PyErr_SetString(g_cancelled, e.what());
    } catch (const FormatError& e) {
      PyErr_SetString(g_format, e.what());
    } catch (const IoError& e) {
      PyErr_SetString(g_io, e.what());
    } catch (const InvalidArgument& e) {
      PyErr_SetString(g_invalid, e.what());
    } catch (const AlgorithmError& e) {
      PyErr_SetString(g_algorithm, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_error, e.what());
    }
  });
}

// ---------------------------------------------------------------------------
// Arguments.

/// Points of `value`: a PointCloud's positions, or an (N, 3) array (in place
/// when C-contiguous float64).
PointsArg points_arg(py::handle value, const std::string& what) {
  PointsArg out;
  if (py::isinstance<PointCloud>(value)) {
    const PointCloud& c = value.cast<const PointCloud&>();
    out.span = c.positions;
    out.keep = py::reinterpret_borrow<py::object>(value);
    return out;
  }
  py::array a = as_array(value, what, "an (N, 3) float32 or float64 array");
  const py::ssize_t n = check_points_array(a, what, value);
  if (a.itemsize() == 8 && (a.flags() & py::array::c_style)) {
    out.span = {reinterpret_cast<const Eigen::Vector3d*>(a.data()), static_cast<std::size_t>(n)};
    out.keep = a;
  } else {
    auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    out.copy.resize(static_cast<std::size_t>(n));
    std::memcpy(static_cast<void*>(out.copy.data()), d.data(), static_cast<std::size_t>(n) * sizeof(Eigen::Vector3d));
    out.span = out.copy;
    out.copied = true;
  }
  check_finite(out.span, what);
  return out;
}

/// A PointCloud argument: the object itself, or a cloud built from an
/// (N, 3) array (a copy).
struct CloudArg {
  std::optional<PointCloud> owned;
  const PointCloud* cloud = nullptr;
  const PointCloud& get() const { return *cloud; }
};

CloudArg cloud_arg(py::handle value, const std::string& what) {
  CloudArg out;
  if (py::isinstance<PointCloud>(value)) {
    out.cloud = &value.cast<const PointCloud&>();
    return out;
  }
  PointsArg pts = points_arg(value, what);
  out.owned.emplace();
  out.owned->positions.assign(pts.span.begin(), pts.span.end());
  out.cloud = &*out.owned;
  return out;
}

/// threads= and progress= taken out of the keywords.
struct CallOptions {
  int threads = 0;
  py::object progress = py::none();
};

CallOptions call_options(py::dict& kw, bool with_progress) {
  CallOptions o;
  if (kw.contains("threads")) {
    py::object t = kw["threads"];
    if (PyBool_Check(t.ptr()) || !PyIndex_Check(t.ptr()) || t.cast<long long>() < 0 || t.cast<long long>() > 4096)
      throw InvalidArgument("threads: expected an integer in [0, 4096] (0 = all hardware threads), got " +
                            py::repr(t).cast<std::string>());
    o.threads = t.cast<int>();
    PyDict_DelItemString(kw.ptr(), "threads");
  }
  if (with_progress && kw.contains("progress")) {
    o.progress = kw["progress"];
    if (!o.progress.is_none() && !PyCallable_Check(o.progress.ptr()))
      throw InvalidArgument("progress: expected a callable progress(fraction) -> bool, got " +
                            py::repr(o.progress).cast<std::string>());
    PyDict_DelItemString(kw.ptr(), "progress");
  }
  return o;
}

/// Runs `f(progress)` without the GIL under a ThreadLimit. The Python
/// progress callback is called with the GIL; returning False (or raising)
/// cancels: svkit.Cancelled, or the callback's own exception.
template <class F>
auto run(const CallOptions& o, F&& f) {
  std::mutex mutex;
  std::optional<py::error_already_set> callback_error;
  ProgressCallback cb;
  if (!o.progress.is_none()) {
    cb = [&](double fraction) {
      py::gil_scoped_acquire gil;
      try {
        py::object r = o.progress(fraction);
        return r.is_none() || r.cast<bool>();
      } catch (py::error_already_set& e) {
        std::lock_guard lock(mutex);
        if (!callback_error) callback_error.emplace(std::move(e));
        return false;
      } catch (const py::cast_error&) {
        return false;
      }
    };
  }
  try {
    py::gil_scoped_release release;
    const ThreadLimit limit(o.threads);
    return f(cb);
  } catch (const Cancelled&) {
    if (callback_error) throw std::move(*callback_error);
    throw;
  }
}

FileFormat format_arg(const std::string& name) { return parse_file_format(name); }

Encoding encoding_arg(const std::string& name) {
  if (name == "binary") return Encoding::Binary;
  if (name == "ascii") return Encoding::Ascii;
  if (name == "binary_compressed") return Encoding::BinaryCompressed;
  throw InvalidArgument("encoding: expected 'binary', 'ascii' or 'binary_compressed', got '" + name + "'");
}

WriteOptions write_options(const std::string& format, const std::string& encoding, const std::string& precision) {
  WriteOptions w;
  w.format = format_arg(format);
  w.encoding = encoding_arg(encoding);
  w.precision = parse_precision(precision);
  return w;
}

/// An int32 label array of `value` (copied when not int32 C-contiguous).
std::vector<std::int32_t> labels_arg(py::handle value, const std::string& what) {
  py::array a = as_array(value, what, "a 1-D integer array");
  if (a.ndim() != 1 || (a.dtype().kind() != 'i' && a.dtype().kind() != 'u')) bad_array(what, "a 1-D integer array", value);
  auto b = py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>::ensure(a);
  return {b.data(), b.data() + b.size()};
}

py::object json_loads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

/// The parameters a result was computed with, kept on the result object.
template <class P>
void attach_params(py::object& result, const P& p) {
  result.attr("_params_json") = py::str(p.to_json());
}
py::object attached_params(py::handle self) {
  if (!py::hasattr(self, "_params_json")) return py::none();
  return json_loads(self.attr("_params_json").cast<std::string>());
}

std::string count_repr(const char* type, std::initializer_list<std::pair<const char*, std::size_t>> counts) {
  std::string s = std::string("<svkit.") + type;
  for (const auto& [k, v] : counts) s += std::string(" ") + k + "=" + std::to_string(v);
  return s + ">";
}

// ---------------------------------------------------------------------------
// Docstrings.
const std::string kPoints =
    "points: PointCloud or (N, 3) float32/float64 array [input units]. A C-contiguous float64 array is read in "
    "place; any other array is converted (a copy). Non-finite rows raise InvalidArgument.\n";
const std::string kCloud =
    "cloud: PointCloud, or (N, 3) float32/float64 array [input units], from which a PointCloud is built (a copy: "
    "PointCloud stores its positions in its own std::vector). Non-finite rows of an array raise InvalidArgument; "
    "a PointCloud read from a file has no such rows (they are skipped and recorded in file_index).\n";
const std::string kThreads = "threads: worker threads, 0 = all hardware threads (results are identical for any count).\n";
const std::string kProgress =
    "progress: callable progress(fraction_done) -> bool, called with fractions in [0, 1]; returning False cancels "
    "(svkit.Cancelled). An exception raised by it cancels too and is re-raised.\n";

template <class P>
std::string doc(const std::string& head, const std::string& args, const std::string& returns) {
  return head + "\n\nArguments:\n    " + args + "\n" + params_doc<P>() + "\nReturns: " + returns +
         "\nRaises: svkit.InvalidArgument (bad parameter or argument, naming it), svkit.Cancelled.\n";
}

// ---------------------------------------------------------------------------
// Result dicts with the keys of the CLI's JSON reports.

/// [a, b, c, d] as the JSON reports print a vector.
py::list list_of(const Eigen::Vector4d& v) {
  py::list l;
  for (int i = 0; i < 4; ++i) l.append(v[i]);
  return l;
}

py::dict mesh_report(const LidarMeshResult& r) {
  py::dict j;
  j["points"] = r.points;
  j["invalid_points"] = r.invalid_points;
  j["voxels"] = r.voxels;
  j["seeds"] = r.seeds;
  const Supervoxels& sv = r.supervoxels;
  const std::size_t isolated = sv.adjacency.isolated();
  j["supervoxels"] = sv.size();
  j["sharp_supervoxels"] = r.sharp.sharp_count;
  j["isolated_supervoxels"] = isolated;
  j["isolated_share"] = sv.size() ? double(isolated) / double(sv.size()) : 0.0;
  j["unassigned_voxels"] = sv.unassigned_voxels;
  const MeshTopology& t = r.topology;
  j["vertices"] = t.vertices;
  j["referenced_vertices"] = t.referenced_vertices;
  j["edges"] = t.edges;
  j["faces"] = t.faces;
  j["boundary_edges"] = t.boundary_edges;
  j["nonmanifold_edges"] = t.nonmanifold_edges;
  j["split_nonmanifold_vertices"] = r.triangulation.nonmanifold_vertices;
  j["max_edge"] = t.edge_length_max;
  j["faces_per_vertex"] = t.faces_per_vertex();
  j["expansions"] = sv.expansions;
  j["adjacency"] = py::dict(py::arg("touching_pairs") = sv.adjacency.touching_pairs,
                            py::arg("reliable_pairs") = sv.adjacency.reliable_pairs);
  j["triangulation"] = json_loads(r.triangulation.counts_json());
  const LidarMeshTiming& tm = r.timing_ms;
  j["timing_ms"] = py::dict(py::arg("voxel") = tm.voxel, py::arg("normals") = tm.normals, py::arg("seeds") = tm.seeds,
                            py::arg("clustering") = tm.clustering, py::arg("adjacency") = tm.adjacency,
                            py::arg("triangulation") = tm.triangulation, py::arg("sharp") = tm.sharp,
                            py::arg("classes") = tm.classes, py::arg("total") = tm.total);
  const GroundResult& g = r.ground;
  j["classes"] = py::dict(py::arg("ground_points") = g.ground_points, py::arg("obstacle_points") = g.obstacle_points,
                          py::arg("unknown_points") = g.unknown_points,
                          py::arg("ground_supervoxels") = g.ground_supervoxels,
                          py::arg("obstacle_supervoxels") = g.obstacle_supervoxels,
                          py::arg("ground_plane") = list_of(g.plane),
                          py::arg("slope_deg") = g.slope_deg, py::arg("ground_height") = g.ground_height,
                          py::arg("height_estimated") = g.height_estimated);
  return j;
}

py::dict segment_report(const SegmentResult& r) {
  py::dict j;
  j["points"] = r.points;
  j["voxels"] = r.voxels;
  j["plane_found"] = r.plane_found;
  j["plane"] = list_of(r.plane);
  j["plane_voxels"] = r.plane_voxels;
  j["outlier_voxels"] = r.outlier_voxels;
  j["foreground_voxels"] = r.foreground_voxels;
  j["seeds"] = r.seeds;
  j["supervoxels"] = r.supervoxels;
  j["supervoxel_points"] = r.supervoxel_points;
  j["kept_points"] = r.kept_points;
  j["kept_fraction"] = r.kept_fraction();
  j["adjacent_pairs"] = r.merge.pairs;
  j["convex_pairs"] = r.merge.convex_pairs;
  j["merged_pairs"] = r.merge.merged_pairs;
  j["bridged_pairs"] = r.bridged_pairs;
  j["junction_pairs"] = r.junction_pairs;
  j["lambda"] = r.merge.lambda;
  j["instances"] = r.instances;
  j["labelled_points"] = r.labelled_points;
  const SegmentTiming& tm = r.timing_ms;
  j["timing_ms"] = py::dict(py::arg("voxel") = tm.voxel, py::arg("plane") = tm.plane,
                            py::arg("outliers") = tm.outliers, py::arg("normals") = tm.normals,
                            py::arg("supervoxels") = tm.supervoxels, py::arg("refine") = tm.refine,
                            py::arg("merge") = tm.merge, py::arg("labels") = tm.labels, py::arg("segment") = tm.total);
  return j;
}

py::list pose_rows(const Eigen::Matrix4d& m) { return to_py(m).cast<py::list>(); }

py::dict score_report(const SegmentationScore& s, const SegmentationScoreParams& p) {
  py::dict j;
  j["background_below"] = p.background_below;
  j["precision_threshold"] = p.precision_threshold;
  j["recall_threshold"] = p.recall_threshold;
  j["points"] = s.points;
  j["gt_instances"] = s.gt_instances;
  j["pred_segments"] = s.pred_segments;
  j["mean_precision"] = s.mean_precision;
  j["mean_recall"] = s.mean_recall;
  j["mean_iou"] = s.mean_iou;
  j["recognition_rate"] = s.recognition_rate;
  j["recognition_rate_with_recall"] = s.recognition_rate_with_recall;
  j["undersegmentation_error"] = s.undersegmentation_error;
  j["undersegmentation_error_min"] = s.undersegmentation_error_min;
  py::list rows;
  for (const InstanceScore& i : s.instances)
    rows.append(py::dict(py::arg("gt_label") = i.gt_label, py::arg("gt_points") = i.gt_points,
                         py::arg("pred_label") = i.pred_label, py::arg("pred_points") = i.pred_points,
                         py::arg("true_positives") = i.true_positives, py::arg("precision") = i.precision,
                         py::arg("recall") = i.recall, py::arg("iou") = i.iou,
                         py::arg("recognised") = i.precision > p.precision_threshold,
                         py::arg("recognised_with_recall") =
                             i.precision > p.precision_threshold && i.recall > p.recall_threshold));
  j["instances"] = rows;
  return j;
}

py::dict register_report(const RegistrationResult& r, bool icp_only) {
  py::dict rep;
  rep["success"] = r.success;
  rep["pose"] = pose_rows(r.pose);
  rep["fitness_mse"] = r.fitness_mse;
  rep["inlier_rmse"] = r.fine.inlier_rmse;
  rep["inlier_fraction"] = r.inlier_fraction;
  rep["converged"] = r.fine.converged;
  if (!r.message.empty()) rep["message"] = r.message;
  rep["source_voxels"] = r.source_points;
  rep["target_voxels"] = r.target_points;
  rep["source_keypoints"] = r.source_keypoints;
  rep["target_keypoints"] = r.target_keypoints;
  if (!icp_only)
    rep["sac_ia"] = py::dict(py::arg("success") = r.coarse.success, py::arg("pose") = pose_rows(r.coarse.pose),
                             py::arg("error") = r.coarse.error, py::arg("fitness_mse") = r.coarse.fitness_mse,
                             py::arg("inliers") = r.coarse.inliers, py::arg("scored_points") = r.coarse.scored_points,
                             py::arg("inlier_fraction") = r.coarse.inlier_fraction(),
                             py::arg("iterations") = r.coarse.iterations, py::arg("hypotheses") = r.coarse.hypotheses);
  rep["icp"] = py::dict(py::arg("iterations") = r.fine.iterations, py::arg("converged") = r.fine.converged,
                        py::arg("fitness_mse") = r.fine.fitness_mse, py::arg("inliers") = r.fine.inliers,
                        py::arg("inlier_fraction") = r.fine.inlier_fraction);
  rep["warnings"] = r.warnings;
  rep["timing_ms"] = py::dict(py::arg("prepare") = r.timing_ms.prepare, py::arg("sac_ia") = r.timing_ms.sac_ia,
                              py::arg("icp") = r.timing_ms.icp, py::arg("registration") = r.timing_ms.total);
  return rep;
}

py::dict instance_pose_report(const InstancePose& in) {
  py::dict j;
  j["label"] = in.label;
  j["pose"] = pose_rows(in.pose);
  j["fitness_mse"] = in.fitness_mse;
  j["inlier_fraction"] = in.inlier_fraction;
  j["high_match"] = in.high_match;
  j["converged"] = in.converged;
  j["ms"] = in.ms;
  j["points"] = in.points;
  j["success"] = in.success;
  if (!in.success) j["message"] = in.message;
  return j;
}

py::dict topology_dict(const MeshTopology& t) {
  return py::dict(py::arg("vertices") = t.vertices, py::arg("referenced_vertices") = t.referenced_vertices,
                  py::arg("edges") = t.edges, py::arg("faces") = t.faces,
                  py::arg("euler_characteristic") = t.euler_characteristic,
                  py::arg("connected_components") = t.connected_components,
                  py::arg("boundary_edges") = t.boundary_edges, py::arg("boundary_loops") = t.boundary_loops,
                  py::arg("nonmanifold_edges") = t.nonmanifold_edges,
                  py::arg("nonmanifold_vertices") = t.nonmanifold_vertices,
                  py::arg("degenerate_faces") = t.degenerate_faces, py::arg("duplicate_faces") = t.duplicate_faces,
                  py::arg("inconsistent_edges") = t.inconsistent_edges, py::arg("edge_length_min") = t.edge_length_min,
                  py::arg("edge_length_mean") = t.edge_length_mean, py::arg("edge_length_max") = t.edge_length_max,
                  py::arg("faces_per_vertex") = t.faces_per_vertex());
}

/// A vector attribute set from an array (a copy), checked for length.
template <class T, class S>
void set_attribute(std::vector<T>& field, py::handle value, std::size_t n, const std::string& what) {
  if (value.is_none()) {
    field.clear();
    return;
  }
  py::array a = as_array(value, what, "an array with one row per point");
  constexpr py::ssize_t cols = Layout<T>::cols;
  const bool shape_ok = cols == 0 ? a.ndim() == 1 : (a.ndim() == 2 && a.shape(1) == cols);
  if (!shape_ok || static_cast<std::size_t>(a.shape(0)) != n)
    bad_array(what, std::to_string(n) + (cols ? " x " + std::to_string(cols) : std::string()) + " values", value);
  auto b = py::array_t<S, py::array::c_style | py::array::forcecast>::ensure(a);
  field.resize(n);
  if (n) std::memcpy(static_cast<void*>(field.data()), b.data(), n * sizeof(T));
}

// ---------------------------------------------------------------------------
// Classes.

void bind_cloud_and_mesh(py::module_& m) {
  py::class_<PointCloud>(m, "PointCloud", py::dynamic_attr(),
                         "Positions plus optional per-point attributes (normals, intensity, ring, colors, labels).\n"
                         "Array attributes are views of the cloud's memory; assigning one copies the array in.")
      .def(py::init([](py::handle positions, py::handle normals, py::handle intensity, py::handle labels,
                       py::handle sensor_origin) {
             PointCloud c;
             PointsArg pts = points_arg(positions, "positions");
             c.positions.assign(pts.span.begin(), pts.span.end());
             set_attribute<Eigen::Vector3f, float>(c.normals, normals, c.size(), "normals");
             set_attribute<float, float>(c.intensity, intensity, c.size(), "intensity");
             set_attribute<std::int32_t, std::int32_t>(c.labels, labels, c.size(), "labels");
             if (!sensor_origin.is_none()) {
               Eigen::Vector3d s;
               assign(s, sensor_origin, "sensor_origin");
               c.sensor_origin = s;
             }
             c.validate();
             return c;
           }),
           py::arg("positions"), py::arg("normals") = py::none(), py::arg("intensity") = py::none(),
           py::arg("labels") = py::none(), py::arg("sensor_origin") = py::none(),
           "PointCloud(positions, normals=None, intensity=None, labels=None, sensor_origin=None): positions (N, 3) "
           "[input units] are copied (a PointCloud owns its arrays); normals (N, 3) float32 unit vectors, intensity "
           "(N,) float32, labels (N,) int32, sensor_origin 3 numbers [input units].")
      .def(py::pickle(
          [](py::object self) {  // every field, copied (pickling is for other processes)
            const PointCloud& c = self.cast<const PointCloud&>();
            auto bytes = [](const auto& v) {
              return py::bytes(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
            };
            return py::make_tuple(bytes(c.positions), bytes(c.normals), bytes(c.intensity), bytes(c.ring),
                                  bytes(c.colors), bytes(c.labels), bytes(c.file_index), c.file_point_count, c.width,
                                  c.height, c.sensor_origin ? to_py(*c.sensor_origin) : py::none());
          },
          [](py::tuple t) {
            if (t.size() != 11) throw InvalidArgument("PointCloud: bad pickle state");
            PointCloud c;
            auto load = [&](auto& v, std::size_t i) {
              const std::string b = t[i].cast<std::string>();
              v.resize(b.size() / sizeof(v[0]));
              if (!b.empty()) std::memcpy(static_cast<void*>(v.data()), b.data(), v.size() * sizeof(v[0]));
            };
            load(c.positions, 0);
            load(c.normals, 1);
            load(c.intensity, 2);
            load(c.ring, 3);
            load(c.colors, 4);
            load(c.labels, 5);
            load(c.file_index, 6);
            c.file_point_count = t[7].cast<std::size_t>();
            c.width = t[8].cast<std::uint32_t>();
            c.height = t[9].cast<std::uint32_t>();
            if (!t[10].is_none()) {
              Eigen::Vector3d s;
              assign(s, t[10], "sensor_origin");
              c.sensor_origin = s;
            }
            c.validate();
            return c;
          }))
      .def("__len__", &PointCloud::size)
      .def("__repr__",
           [](const PointCloud& c) {
             std::string s = count_repr("PointCloud", {{"points", c.size()}});
             std::string attrs;
             if (c.has_normals()) attrs += " normals";
             if (c.has_intensity()) attrs += " intensity";
             if (c.has_ring()) attrs += " ring";
             if (c.has_colors()) attrs += " colors";
             if (c.has_labels()) attrs += " labels";
             return attrs.empty() ? s : s.substr(0, s.size() - 1) + " with" + attrs + ">";
           })
      .def_property_readonly("positions", [](py::object self) { return view(self.cast<PointCloud&>().positions, self); },
                             "(N, 3) float64 view [input units]")
      .def_property(
          "normals", [](py::object self) { return view(self.cast<PointCloud&>().normals, self); },
          [](PointCloud& c, py::handle v) { set_attribute<Eigen::Vector3f, float>(c.normals, v, c.size(), "normals"); },
          "(N, 3) float32 unit normals (view), empty (0, 3) when absent")
      .def_property(
          "intensity", [](py::object self) { return view(self.cast<PointCloud&>().intensity, self); },
          [](PointCloud& c, py::handle v) { set_attribute<float, float>(c.intensity, v, c.size(), "intensity"); },
          "(N,) float32 sensor intensity (view), empty when absent")
      .def_property(
          "labels", [](py::object self) { return view(self.cast<PointCloud&>().labels, self); },
          [](PointCloud& c, py::handle v) { set_attribute<std::int32_t, std::int32_t>(c.labels, v, c.size(), "labels"); },
          "(N,) int32 labels (view), empty when absent")
      .def_property_readonly("ring", [](py::object self) { return view(self.cast<PointCloud&>().ring, self); },
                             "(N,) uint16 laser ring (view), empty when absent")
      .def_property_readonly("colors", [](py::object self) { return view(self.cast<PointCloud&>().colors, self); },
                             "(N, 3) uint8 RGB (view), empty when absent")
      .def_property_readonly("file_index", [](py::object self) { return view(self.cast<PointCloud&>().file_index, self); },
                             "(N,) uint32 index in the file of each stored point (view); empty = identity")
      .def_property_readonly("file_points", &PointCloud::file_points, "points the file stores, invalid ones included")
      .def_readonly("width", &PointCloud::width)
      .def_readonly("height", &PointCloud::height)
      .def_property_readonly(
          "sensor_origin",
          [](const PointCloud& c) -> py::object {
            if (!c.sensor_origin) return py::none();
            return to_py(*c.sensor_origin);
          },
          "sensor position the file records (x, y, z) [input units], or None");

  py::class_<TriangleMesh>(m, "TriangleMesh", py::dynamic_attr(),
                           "Triangle mesh: vertices (V, 3) float64, faces (F, 3) uint32 (views), optional vertex "
                           "normals, colours and named per-vertex properties.")
      .def(py::init([](py::handle vertices, py::handle faces) {
             TriangleMesh mesh;
             PointsArg v = points_arg(vertices, "vertices");
             mesh.vertices.assign(v.span.begin(), v.span.end());
             py::array f = as_array(faces, "faces", "an (F, 3) integer array");
             if (f.ndim() != 2 || f.shape(1) != 3 || (f.dtype().kind() != 'i' && f.dtype().kind() != 'u'))
               bad_array("faces", "an (F, 3) integer array", faces);
             auto fi = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(f);
             mesh.faces.resize(static_cast<std::size_t>(f.shape(0)));
             for (std::size_t i = 0; i < mesh.faces.size(); ++i)
               for (int k = 0; k < 3; ++k) {
                 const std::int64_t x = fi.data()[3 * i + static_cast<std::size_t>(k)];
                 if (x < 0 || static_cast<std::size_t>(x) >= mesh.vertices.size())
                   throw InvalidArgument("faces: row " + std::to_string(i) + " refers to vertex " + std::to_string(x) +
                                         " of " + std::to_string(mesh.vertices.size()));
                 mesh.faces[i][static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(x);
               }
             return mesh;
           }),
           py::arg("vertices"), py::arg("faces"), "TriangleMesh(vertices, faces): both copied.")
      .def("__repr__", [](const TriangleMesh& t) {
        return count_repr("TriangleMesh", {{"vertices", t.num_vertices()}, {"faces", t.num_faces()}});
      })
      .def_property_readonly("vertices", [](py::object self) { return view(self.cast<TriangleMesh&>().vertices, self); },
                             "(V, 3) float64 view [input units]")
      .def_property_readonly("faces", [](py::object self) { return view(self.cast<TriangleMesh&>().faces, self); },
                             "(F, 3) uint32 view, counter-clockwise seen from the front")
      .def_property_readonly("vertex_normals",
                             [](py::object self) { return view(self.cast<TriangleMesh&>().vertex_normals, self); })
      .def_property_readonly("vertex_colors",
                             [](py::object self) { return view(self.cast<TriangleMesh&>().vertex_colors, self); })
      .def_property_readonly(
          "vertex_properties",
          [](py::object self) {
            py::dict d;
            for (const VertexProperty& p : self.cast<TriangleMesh&>().vertex_properties)
              d[py::str(p.name)] = view(p.values, self);
            return d;
          },
          "name -> (V,) float64 view of each extra per-vertex scalar (supervoxel_id, width, class, sharp)");

  py::class_<MeshTopology>(m, "MeshTopology", "Counts of mesh_topology (see topology.h).")
      .def("to_dict", &topology_dict)
      .def("__repr__", [](const MeshTopology& t) {
        return count_repr("MeshTopology", {{"vertices", t.vertices}, {"edges", t.edges}, {"faces", t.faces},
                                           {"boundary_edges", t.boundary_edges},
                                           {"nonmanifold_edges", t.nonmanifold_edges}});
      })
      .def("__getattr__", [](const MeshTopology& t, const std::string& name) -> py::object {
        py::dict d = topology_dict(t);
        if (!d.contains(name)) throw py::attribute_error("MeshTopology has no attribute '" + name + "'");
        return d[py::str(name)];
      });
}

// Results of the stages on positions.
void bind_stage_results(py::module_& m) {
  py::class_<Voxels>(m, "Voxels", "voxel_grid result: occupied voxels in ascending key order.")
      .def_readonly("voxel_size", &Voxels::voxel_size)
      .def_property_readonly("origin", [](py::object self) { return view(self.cast<Voxels&>().origin, self); })
      .def_property_readonly("centroids", [](py::object self) { return view(self.cast<Voxels&>().centroids, self); },
                             "(V, 3) float64 mean of the member points")
      .def_property_readonly("coords", [](py::object self) { return view(self.cast<Voxels&>().coords, self); },
                             "(V, 3) int32 voxel coordinates")
      .def_property_readonly("counts", [](py::object self) { return view(self.cast<Voxels&>().counts, self); })
      .def_property_readonly("point_to_voxel",
                             [](py::object self) { return view(self.cast<Voxels&>().point_to_voxel, self); })
      .def("__len__", &Voxels::size)
      .def("__repr__", [](const Voxels& v) { return count_repr("Voxels", {{"voxels", v.size()}}); });

  py::class_<FilterResult>(m, "FilterResult", "Indices kept and removed by an outlier filter (ascending).")
      .def_property_readonly("kept", [](py::object self) { return view(self.cast<FilterResult&>().kept, self); })
      .def_property_readonly("removed", [](py::object self) { return view(self.cast<FilterResult&>().removed, self); })
      .def("__repr__", [](const FilterResult& f) {
        return count_repr("FilterResult", {{"kept", f.kept.size()}, {"removed", f.removed.size()}});
      });

  py::class_<PlaneResult>(m, "PlaneResult", "fit_plane_ransac result.")
      .def_readonly("success", &PlaneResult::success)
      .def_property_readonly("coefficients",
                             [](py::object self) { return view(self.cast<PlaneResult&>().coefficients, self); },
                             "(a, b, c, d) of a x + b y + c z + d = 0, unit normal")
      .def_property_readonly("inliers", [](py::object self) { return view(self.cast<PlaneResult&>().inliers, self); })
      .def_readonly("rms", &PlaneResult::rms, "RMS distance of the inliers [input units]")
      .def_readonly("iterations", &PlaneResult::iterations)
      .def("__repr__", [](const PlaneResult& p) {
        return count_repr("PlaneResult", {{"success", p.success}, {"inliers", p.inliers.size()}});
      });

}

// Results of the methods, with to_dict() giving the CLI report keys.
void bind_method_results(py::module_& m) {
  py::class_<LidarMeshResult>(m, "LidarMeshResult", py::dynamic_attr(), "reconstruct_lidar_frame result.")
      .def_property_readonly("mesh", [](py::object self) { return py::cast(&self.cast<LidarMeshResult&>().mesh,
                                                                           py::return_value_policy::reference_internal, self); })
      .def_property_readonly(
          "point_supervoxel", [](py::object self) { return view(self.cast<LidarMeshResult&>().point_supervoxel, self); },
          "(N,) int32 per input point: supervoxel id, -1 = none")
      .def_property_readonly("point_sharp",
                             [](py::object self) { return view(self.cast<LidarMeshResult&>().point_sharp, self); },
                             "(N,) uint8 per input point: 1 when its supervoxel is sharp")
      .def_property_readonly(
          "point_class",
          [](py::object self) {
            const auto& c = self.cast<LidarMeshResult&>().ground.point_class;
            static_assert(sizeof(GroundClass) == 1);
            return py::array_t<std::uint8_t>({static_cast<py::ssize_t>(c.size())}, {1},
                                             reinterpret_cast<const std::uint8_t*>(c.data()), self);
          },
          "(N,) uint8 per input point: 0 unknown, 1 ground, 2 obstacle")
      .def_property_readonly(
          "supervoxel_centres",
          [](py::object self) { return view(self.cast<LidarMeshResult&>().supervoxels.centres, self); },
          "(S, 3) float64 [m]")
      .def_property_readonly(
          "supervoxel_normals",
          [](py::object self) { return view(self.cast<LidarMeshResult&>().supervoxels.normals, self); })
      .def_property_readonly(
          "supervoxel_widths",
          [](py::object self) { return view(self.cast<LidarMeshResult&>().supervoxels.widths, self); }, "[m]")
      .def_property_readonly("topology", [](const LidarMeshResult& r) { return r.topology; })
      .def_readonly("points", &LidarMeshResult::points)
      .def_readonly("invalid_points", &LidarMeshResult::invalid_points)
      .def_readonly("voxels", &LidarMeshResult::voxels)
      .def_readonly("seeds", &LidarMeshResult::seeds)
      .def_property_readonly("supervoxels", [](const LidarMeshResult& r) { return r.supervoxels.size(); })
      .def_property_readonly("sharp_supervoxels", [](const LidarMeshResult& r) { return r.sharp.sharp_count; })
      .def("to_dict",
           [](py::object self) {
             py::dict d = mesh_report(self.cast<LidarMeshResult&>());
             d["params"] = attached_params(self);
             return d;
           },
           "The keys of `svkit mesh --report` for one frame (no coverage, input or output: those are the CLI's).")
      .def("__repr__", [](const LidarMeshResult& r) {
        return count_repr("LidarMeshResult", {{"points", r.points}, {"supervoxels", r.supervoxels.size()},
                                              {"vertices", r.mesh.num_vertices()}, {"faces", r.mesh.num_faces()}});
      });

  py::class_<SegmentResult>(m, "SegmentResult", py::dynamic_attr(), "segment_instances result.")
      .def_property_readonly("labels", [](py::object self) { return view(self.cast<SegmentResult&>().labels, self); },
                             "(N,) int32 per input point, 0 = background, 1..n instances")
      .def_property_readonly("plane", [](py::object self) { return view(self.cast<SegmentResult&>().plane, self); })
      .def_readonly("instances", &SegmentResult::instances)
      .def_readonly("points", &SegmentResult::points)
      .def_readonly("plane_found", &SegmentResult::plane_found)
      .def_readonly("voxel_size", &SegmentResult::voxel_size, "as used [input units]")
      .def_readonly("seed_size", &SegmentResult::seed_size, "as used [input units]")
      .def_readonly("supervoxels", &SegmentResult::supervoxels)
      .def_readonly("labelled_points", &SegmentResult::labelled_points)
      .def("to_dict",
           [](py::object self) {
             py::dict d = segment_report(self.cast<SegmentResult&>());
             d["params"] = attached_params(self);
             return d;
           },
           "The figures of `svkit segment --report` (keys as there; params are the SegmentParams fields).")
      .def("__repr__", [](const SegmentResult& r) {
        return count_repr("SegmentResult", {{"points", r.points}, {"instances", r.instances},
                                            {"labelled_points", r.labelled_points}});
      });

  py::class_<SegmentationScore>(m, "SegmentationScore", py::dynamic_attr(), "score_segmentation result.")
      .def_readonly("points", &SegmentationScore::points)
      .def_readonly("gt_instances", &SegmentationScore::gt_instances)
      .def_readonly("pred_segments", &SegmentationScore::pred_segments)
      .def_readonly("mean_precision", &SegmentationScore::mean_precision)
      .def_readonly("mean_recall", &SegmentationScore::mean_recall)
      .def_readonly("mean_iou", &SegmentationScore::mean_iou)
      .def_readonly("recognition_rate", &SegmentationScore::recognition_rate)
      .def_readonly("recognition_rate_with_recall", &SegmentationScore::recognition_rate_with_recall)
      .def_readonly("undersegmentation_error", &SegmentationScore::undersegmentation_error)
      .def_readonly("undersegmentation_error_min", &SegmentationScore::undersegmentation_error_min)
      .def("to_dict",
           [](py::object self) {
             SegmentationScoreParams p;
             py::object given = attached_params(self);
             if (!given.is_none()) p = params_from<SegmentationScoreParams>(given.cast<py::dict>(), "score");
             return score_report(self.cast<SegmentationScore&>(), p);
           },
           "The figures of `svkit eval --json` (keys as there).")
      .def("__repr__", [](const SegmentationScore& s) {
        return count_repr("SegmentationScore", {{"points", s.points}, {"gt_instances", s.gt_instances},
                                                {"pred_segments", s.pred_segments}}) +
               "";
      });

  py::class_<RegistrationResult>(m, "RegistrationResult", py::dynamic_attr(), "register_clouds result.")
      .def_property_readonly("pose", [](py::object self) { return view(self.cast<RegistrationResult&>().pose, self); },
                             "(4, 4) float64 source -> target (view)")
      .def_property_readonly("transform",
                             [](py::object self) { return view(self.cast<RegistrationResult&>().pose, self); },
                             "the same as pose")
      .def_readonly("success", &RegistrationResult::success)
      .def_readonly("fitness_mse", &RegistrationResult::fitness_mse, "[input units^2]")
      .def_readonly("inlier_fraction", &RegistrationResult::inlier_fraction)
      .def_readonly("message", &RegistrationResult::message)
      .def_readonly("warnings", &RegistrationResult::warnings)
      .def("to_dict",
           [](py::object self) {
             py::object p = attached_params(self);
             const bool icp_only = !p.is_none() && p["icp_only"].cast<bool>();
             py::dict d = register_report(self.cast<RegistrationResult&>(), icp_only);
             d["params"] = p;
             return d;
           },
           "The figures of `svkit register --report` (keys as there; params are the RegistrationParams fields).")
      .def("__repr__", [](const RegistrationResult& r) {
        std::ostringstream s;
        s << "<svkit.RegistrationResult success=" << (r.success ? "True" : "False") << " fitness_mse=" << r.fitness_mse
          << " inlier_fraction=" << r.inlier_fraction << ">";
        return s.str();
      });

  py::class_<InstancePose>(m, "InstancePose", "One instance of localize_instances.")
      .def_readonly("label", &InstancePose::label)
      .def_readonly("points", &InstancePose::points)
      .def_readonly("success", &InstancePose::success)
      .def_property_readonly("pose", [](py::object self) { return view(self.cast<InstancePose&>().pose, self); },
                             "(4, 4) float64 template -> scene (view)")
      .def_readonly("fitness_mse", &InstancePose::fitness_mse)
      .def_readonly("inlier_fraction", &InstancePose::inlier_fraction)
      .def_readonly("high_match", &InstancePose::high_match)
      .def_readonly("converged", &InstancePose::converged)
      .def_readonly("message", &InstancePose::message)
      .def("to_dict", &instance_pose_report)
      .def("__repr__", [](const InstancePose& p) {
        return count_repr("InstancePose", {{"label", static_cast<std::size_t>(p.label)}, {"points", p.points}});
      });

  py::class_<LocalizeResult>(m, "LocalizeResult", py::dynamic_attr(), "localize_instances result.")
      .def_property_readonly("instances",
                             [](py::object self) {
                               py::list l;
                               for (auto& in : self.cast<LocalizeResult&>().instances)
                                 l.append(py::cast(&in, py::return_value_policy::reference_internal, self));
                               return l;
                             })
      .def_readonly("high_registration_rate", &LocalizeResult::high_registration_rate)
      .def_readonly("voxel_size", &LocalizeResult::voxel_size)
      .def_readonly("warnings", &LocalizeResult::warnings)
      .def("to_dict",
           [](py::object self) {
             const LocalizeResult& r = self.cast<LocalizeResult&>();
             py::dict d;
             py::list l;
             for (const auto& in : r.instances) l.append(instance_pose_report(in));
             d["instances"] = l;
             d["high_registration_rate"] = r.high_registration_rate;
             d["warnings"] = r.warnings;
             d["params"] = attached_params(self);
             return d;
           },
           "Instances with the keys of `svkit localize`'s output.")
      .def("__repr__", [](const LocalizeResult& r) {
        return count_repr("LocalizeResult", {{"instances", r.instances.size()}});
      });

}

// Synthetic data and captures.
void bind_synth_and_capture(py::module_& m) {
  py::class_<SynthLidarFrame>(m, "SynthLidarFrame", "synth_lidar_frame result with its ground truth.")
      .def_property_readonly("cloud", [](py::object self) {
        return py::cast(&self.cast<SynthLidarFrame&>().cloud, py::return_value_policy::reference_internal, self);
      }, "positions, intensity, ring, labels (= object id), sensor_origin")
      .def_property_readonly("true_range", [](py::object self) { return view(self.cast<SynthLidarFrame&>().true_range, self); },
                             "(N,) float64 noise-free range [m]")
      .def_property_readonly("obstacle", [](const SynthLidarFrame& f) { return owned(f.obstacle_flags()); },
                             "(N,) uint8: 1 on obstacles")
      .def_property_readonly("sensor_position", [](py::object self) {
        return view(self.cast<SynthLidarFrame&>().sensor_position, self);
      })
      .def_readonly("rays", &SynthLidarFrame::rays)
      .def_readonly("rays_without_return", &SynthLidarFrame::rays_without_return)
      .def("__repr__", [](const SynthLidarFrame& f) {
        return count_repr("SynthLidarFrame", {{"points", f.cloud.size()}, {"rays", f.rays}});
      });

  py::class_<BinTemplate>(m, "BinTemplate", "The part of a synthetic bin: mesh and surface samples [mm].")
      .def_property_readonly("mesh", [](py::object self) {
        return py::cast(&self.cast<BinTemplate&>().mesh, py::return_value_policy::reference_internal, self);
      })
      .def_property_readonly("cloud", [](py::object self) {
        return py::cast(&self.cast<BinTemplate&>().cloud, py::return_value_policy::reference_internal, self);
      })
      .def_readonly("size", &BinTemplate::size, "bounding-box diagonal [mm]");

  py::class_<SynthBinScene>(m, "SynthBinScene", "synth_bin result: a depth-camera scene of a pile [mm].")
      .def_property_readonly("cloud", [](py::object self) {
        return py::cast(&self.cast<SynthBinScene&>().cloud, py::return_value_policy::reference_internal, self);
      }, "positions, normals?, labels = part k (1..n), 0 = table / adhesion / flying pixels")
      .def_property_readonly("poses",
                             [](py::object self) {
                               py::list l;
                               for (const auto& p : self.cast<SynthBinScene&>().poses) l.append(view(p, self));
                               return l;
                             },
                             "poses[k-1]: (4, 4) template -> scene of part k")
      .def_property_readonly("visible_fraction",
                             [](py::object self) { return view(self.cast<SynthBinScene&>().visible_fraction, self); })
      .def_property_readonly("part_points", [](const SynthBinScene& s) {
        std::vector<std::uint64_t> v(s.part_points.begin(), s.part_points.end());
        return owned(std::move(v));
      })
      .def_property_readonly("part_template", [](py::object self) {
        return py::cast(&self.cast<SynthBinScene&>().part_template, py::return_value_policy::reference_internal, self);
      })
      .def("__repr__", [](const SynthBinScene& s) {
        return count_repr("SynthBinScene", {{"points", s.cloud.size()}, {"parts", s.poses.size()}});
      });

  py::class_<VelodyneFrame>(m, "VelodyneFrame", "One revolution of a Velodyne capture.")
      .def_readonly("index", &VelodyneFrame::index)
      .def_readonly("timestamp", &VelodyneFrame::timestamp, "[s since the epoch]")
      .def_readonly("end_timestamp", &VelodyneFrame::end_timestamp)
      .def_readonly("packets", &VelodyneFrame::packets)
      .def_readonly("firings", &VelodyneFrame::firings)
      .def_readonly("start_azimuth_deg", &VelodyneFrame::start_azimuth_deg)
      .def_readonly("azimuth_span_deg", &VelodyneFrame::azimuth_span_deg)
      .def_readonly("complete", &VelodyneFrame::complete)
      .def_property_readonly("cloud", [](py::object self) {
        return py::cast(&self.cast<VelodyneFrame&>().cloud, py::return_value_policy::reference_internal, self);
      })
      .def("__repr__", [](const VelodyneFrame& f) {
        return count_repr("VelodyneFrame", {{"index", f.index}, {"points", f.cloud.size()}});
      });

  py::class_<VelodyneFrameReader>(m, "VelodyneFrameReader",
                                  "Iterates the frames of a .pcap/.pcapng Velodyne capture, one frame in memory.")
      .def("__iter__", [](py::object self) { return self; })
      .def("__next__", [](VelodyneFrameReader& r) {
        auto frame = std::make_unique<VelodyneFrame>();
        bool more = false;
        {
          py::gil_scoped_release release;
          more = r.next(*frame);
        }
        if (!more) throw py::stop_iteration();
        return frame;
      })
      .def_property_readonly("packets", [](const VelodyneFrameReader& r) { return r.stats().data_packets; })
      .def_property_readonly("frames", [](const VelodyneFrameReader& r) { return r.stats().frames; });
}

// ---------------------------------------------------------------------------
// Functions.

void bind_io(py::module_& m) {
  m.def(
      "read_point_cloud",
      [](const std::filesystem::path& path, const std::string& format) {
        ReadOptions o;
        o.format = format_arg(format);
        py::gil_scoped_release release;
        return read_point_cloud(path, o);
      },
      py::arg("path"), py::arg("format") = "auto",
      "read_point_cloud(path, format='auto') -> PointCloud\n\nReads PLY, PCD, XYZ/TXT, KITTI .bin or nuScenes .pcd.bin "
      "(format from the extension, or one of 'ply', 'pcd', 'xyz', 'kitti', 'nuscenes'). NaN rows of the file are "
      "skipped and recorded in file_index. Raises IoError / FormatError naming the file.");
  m.def(
      "write_point_cloud",
      [](const std::filesystem::path& path, py::handle cloud, const std::string& format, const std::string& encoding,
         const std::string& precision) {
        CloudArg c = cloud_arg(cloud, "cloud");
        const WriteOptions w = write_options(format, encoding, precision);
        py::gil_scoped_release release;
        write_point_cloud(path, c.get(), w);
      },
      py::arg("path"), py::arg("cloud"), py::arg("format") = "auto", py::arg("encoding") = "binary",
      py::arg("precision") = "auto",
      "write_point_cloud(path, cloud, format='auto', encoding='binary', precision='auto')\n\nWrites with every "
      "attribute, atomically (temporary file + rename). encoding: 'binary', 'ascii', 'binary_compressed'; "
      "precision: 'auto' (float32 unless that moves a coordinate by more than 1e-4), 'float', 'double'.");
  m.def(
      "read_mesh",
      [](const std::filesystem::path& path, const std::string& format) {
        ReadOptions o;
        o.format = format_arg(format);
        py::gil_scoped_release release;
        return read_mesh(path, o);
      },
      py::arg("path"), py::arg("format") = "auto",
      "read_mesh(path, format='auto') -> TriangleMesh\n\nPLY, OFF, OBJ; polygons are fan-triangulated.");
  m.def(
      "write_mesh",
      [](const std::filesystem::path& path, const TriangleMesh& mesh, const std::string& format, const std::string& encoding,
         const std::string& precision) {
        const WriteOptions w = write_options(format, encoding, precision);
        py::gil_scoped_release release;
        write_mesh(path, mesh, w);
      },
      py::arg("path"), py::arg("mesh"), py::arg("format") = "auto", py::arg("encoding") = "binary",
      py::arg("precision") = "auto",
      "write_mesh(path, mesh, format='auto', encoding='binary', precision='auto')\n\nPLY (with normals, colours and "
      "vertex properties), OFF or OBJ, atomically; the bytes are those `svkit mesh` writes.");
  m.def(
      "mesh_topology",
      [](const TriangleMesh& mesh) {
        py::gil_scoped_release release;
        return mesh_topology(mesh);
      },
      py::arg("mesh"), "mesh_topology(mesh) -> MeshTopology: vertices, edges, faces, boundary and non-manifold counts, "
                       "Euler characteristic, edge lengths [input units].");
  m.def(
      "sample_mesh_points",
      [](const TriangleMesh& mesh, std::size_t samples, std::uint64_t seed) {
        py::gil_scoped_release release;
        return sample_mesh_points(mesh, samples, seed);
      },
      py::arg("mesh"), py::arg("samples"), py::arg("seed") = 1,
      "sample_mesh_points(mesh, samples, seed=1) -> PointCloud: points uniform by area with their face normals "
      "(a template for localize_instances, as `svkit localize` makes from a mesh).");
  m.def(
      "capture_frames",
      [](const std::filesystem::path& path, py::kwargs kwargs) {
        py::dict kw(kwargs);
        std::optional<VelodyneCalibration> calib;
        if (kw.contains("calibration")) {
          calib = read_calibration(kw["calibration"].cast<std::filesystem::path>());
          PyDict_DelItemString(kw.ptr(), "calibration");
        }
        VelodyneFrameParams p = params_from<VelodyneFrameParams>(kw, "capture_frames", ", calibration");
        if (calib) p.calibration = *calib;
        p.validate();
        return std::make_unique<VelodyneFrameReader>(path, p);
      },
      py::arg("path"),
      ("capture_frames(path, **params) -> VelodyneFrameReader\n\nIterates the frames of a Velodyne .pcap/.pcapng "
       "capture (HDL-32E, VLP-16). calibration='file.yaml|xml' reads a calibration file.\n\n" +
       params_doc<VelodyneFrameParams>())
          .c_str());
  m.def(
      "_points_copied",
      [](py::handle points) { return points_arg(points, "points").copied; }, py::arg("points"),
      "Whether the position-only functions copy this array (False: it is read in place). For tests.");
}

/// The result of `f` as a Python object (a vector becomes an array owning it).
template <class R>
py::object to_object(R&& r) {
  if constexpr (requires { r.data(); r.size(); typename std::decay_t<R>::value_type; }) {
    return owned(std::forward<R>(r));
  } else {
    return py::cast(std::forward<R>(r));
  }
}

/// name(points, **P fields, threads=): a stage on positions, `f(span, params)`.
template <class P, class F>
void def_points_stage(py::module_& m, const char* name, F f, const std::string& head, const std::string& returns) {
  m.def(
      name,
      [name, f](py::handle points, py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, false);
        const auto p = params_from<P>(kw, name, ", threads");
        PointsArg pts = points_arg(points, "points");
        return to_object(run(o, [&](const ProgressCallback&) { return f(pts.span, p); }));
      },
      py::arg("points"), doc<P>(head, kPoints + "    " + kThreads, returns).c_str());
}

/// name(cloud, **P fields, threads=, progress=): a method on a PointCloud,
/// `f(cloud, params, progress)`; the result keeps its params for to_dict().
template <class P, class F>
void def_cloud_method(py::module_& m, const char* name, F f, const std::string& head, const std::string& returns) {
  m.def(
      name,
      [name, f](py::handle cloud, py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, true);
        const auto p = params_from<P>(kw, name, ", threads, progress");
        CloudArg c = cloud_arg(cloud, "cloud");
        py::object r = to_object(run(o, [&](const ProgressCallback& cb) { return f(c.get(), p, cb); }));
        attach_params(r, p);
        return r;
      },
      py::arg("cloud"), doc<P>(head, kCloud + "    " + kThreads + "    " + kProgress, returns).c_str());
}

void bind_stages(py::module_& m) {
  def_points_stage<VoxelGridParams>(
      m, "voxel_grid", [](auto pts, const auto& p) { return voxel_grid(pts, p); },
      "voxel_grid(points, **params) -> Voxels\n\nOccupied voxels of a grid with the given edge.",
      "Voxels (centroids, counts, point_to_voxel, coords)");
  def_points_stage<NormalParams>(
      m, "estimate_normals", [](auto pts, const auto& p) { return estimate_normals(pts, p); },
      "estimate_normals(points, **params) -> (N, 3) float32\n\nPCA (or jet) normals over the k nearest neighbours, "
      "facing the viewpoint.",
      "(N, 3) float32 unit normals");
  def_points_stage<StatisticalOutlierParams>(
      m, "remove_statistical_outliers", [](auto pts, const auto& p) { return remove_statistical_outliers(pts, p); },
      "remove_statistical_outliers(points, **params) -> FilterResult\n\nRemoves points whose mean distance to their "
      "k neighbours exceeds mean + std_mul x stddev.",
      "FilterResult (kept, removed indices)");
  def_points_stage<RadiusOutlierParams>(
      m, "remove_radius_outliers", [](auto pts, const auto& p) { return remove_radius_outliers(pts, p); },
      "remove_radius_outliers(points, **params) -> FilterResult\n\nRemoves points with fewer than min_neighbors "
      "others within radius.",
      "FilterResult (kept, removed indices)");
  def_points_stage<PlaneParams>(
      m, "fit_plane_ransac", [](auto pts, const auto& p) { return fit_plane_ransac(pts, p); },
      "fit_plane_ransac(points, **params) -> PlaneResult\n\nSeeded RANSAC plane with an optional least-squares "
      "refit.",
      "PlaneResult (success, coefficients, inliers, rms)");
}

void bind_methods(py::module_& m) {
  def_cloud_method<LidarMeshParams>(
      m, "reconstruct_lidar_frame",
      [](const PointCloud& c, const auto& p, const ProgressCallback& cb) { return reconstruct_lidar_frame(c, p, cb); },
      "reconstruct_lidar_frame(cloud, **params) -> LidarMeshResult\n\nOne sparse LiDAR frame -> variable-scale "
      "supervoxels -> dual Delaunay mesh with sharp (obstacle) supervoxels and ground / obstacle classes; what "
      "`svkit mesh` runs. Lengths in metres. The sensor defaults to (0, 0, 0) as in C++; `svkit mesh` uses the "
      "file's sensor origin when it has one: pass sensor=cloud.sensor_origin for the same mesh.",
      "LidarMeshResult (mesh, point_supervoxel, point_sharp, point_class, counts, to_dict())");
  def_cloud_method<SegmentParams>(
      m, "segment_instances",
      [](const PointCloud& c, const auto& p, const ProgressCallback& cb) { return segment_instances(c, p, cb); },
      "segment_instances(cloud, **params) -> SegmentResult\n\nInstance segmentation of stacked objects seen by a "
      "depth camera (supervoxels, MLS refinement, merging); what `svkit segment` runs. Lengths in the input's "
      "units; voxel_size = 0 and seed_size = 0 are derived from the point spacing. The viewpoint defaults to the "
      "origin as in C++; `svkit segment` uses the file's sensor origin when it has one.",
      "SegmentResult (labels, instances, counts, to_dict())");
  m.def(
      "score_segmentation",
      [](py::handle ground_truth, py::handle predicted, py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, false);
        const auto p = params_from<SegmentationScoreParams>(kw, "score_segmentation", ", threads");
        const std::vector<std::int32_t> gt = labels_arg(ground_truth, "ground_truth");
        const std::vector<std::int32_t> pred = labels_arg(predicted, "predicted");
        py::object r = py::cast(run(o, [&](const ProgressCallback&) { return score_segmentation(gt, pred, p); }));
        attach_params(r, p);
        return r;
      },
      py::arg("ground_truth"), py::arg("predicted"),
      doc<SegmentationScoreParams>(
          "score_segmentation(ground_truth, predicted, **params) -> SegmentationScore\n\nPer-point instance labels "
          "scored against ground truth (precision, recall, IoU, recognition rate, under-segmentation error); what "
          "`svkit eval` reports.",
          "ground_truth, predicted: 1-D integer arrays of one label per point, same length (copied to int32).\n    " +
              kThreads,
          "SegmentationScore (means, rates, to_dict() with per-instance rows)")
          .c_str());
  m.def(
      "register_clouds",
      [](py::handle source, py::handle target, py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, true);
        const auto p = params_from<RegistrationParams>(kw, "register_clouds", ", threads, progress");
        CloudArg s = cloud_arg(source, "source");
        CloudArg t = cloud_arg(target, "target");
        py::object r = py::cast(
            run(o, [&](const ProgressCallback& cb) { return register_clouds(s.get(), t.get(), p, cb); }));
        attach_params(r, p);
        return r;
      },
      py::arg("source"), py::arg("target"),
      doc<RegistrationParams>(
          "register_clouds(source, target, **params) -> RegistrationResult\n\nRigid pose source -> target: voxel "
          "grid, normals, FPFH, SAC-IA, ICP; what `svkit register` runs. Lengths in the input's units; 0 = derived "
          "from the voxel size.",
          "source, target: " + kCloud + "    " + kThreads + "    " + kProgress,
          "RegistrationResult (pose / transform (4, 4), fitness_mse, inlier_fraction, to_dict())")
          .c_str());
  m.def(
      "localize_instances",
      [](py::handle scene, py::handle labels, py::handle part, py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, true);
        const auto p = params_from<LocalizeParams>(kw, "localize_instances", ", threads, progress");
        CloudArg s = cloud_arg(scene, "scene");
        CloudArg t = cloud_arg(part, "part");
        const std::vector<std::int32_t> l = labels_arg(labels, "labels");
        py::object r = py::cast(
            run(o, [&](const ProgressCallback& cb) { return localize_instances(s.get(), l, t.get(), p, cb); }));
        attach_params(r, p);
        return r;
      },
      py::arg("scene"), py::arg("labels"), py::arg("part"),
      doc<LocalizeParams>(
          "localize_instances(scene, labels, part, **params) -> LocalizeResult\n\nRegisters the template `part` to "
          "every labelled segment of `scene` (S2); what `svkit localize` runs. A mesh template is sampled first with "
          "sample_mesh_points.",
          "scene, part: " + kCloud + "    labels: one int label per scene point (0 = background).\n    " + kThreads +
              "    " + kProgress,
          "LocalizeResult (instances with pose (4, 4), fitness_mse, high_match)")
          .c_str());
  m.def(
      "synth_lidar_frame",
      [](py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, false);
        auto p = params_from<SynthFrameParams>(kw, "synth_lidar_frame", ", threads");
        p.scene.seed = p.seed;
        p.lidar.seed = p.seed;
        return run(o, [&](const ProgressCallback&) { return synth_lidar_frame(p.scene, p.lidar); });
      },
      doc<SynthFrameParams>("synth_lidar_frame(**params) -> SynthLidarFrame\n\nA synthetic HDL-32E revolution over a "
                            "seeded random scene, with ground truth; what `svkit synth lidar` writes.",
                            kThreads, "SynthLidarFrame (cloud with labels = object ids, true_range, obstacle)")
          .c_str());
  m.def(
      "synth_bin",
      [](py::kwargs kwargs) {
        py::dict kw(kwargs);
        const CallOptions o = call_options(kw, false);
        const auto p = params_from<SynthBinParams>(kw, "synth_bin", ", threads");
        return run(o, [&](const ProgressCallback&) { return synth_bin(p); });
      },
      doc<SynthBinParams>("synth_bin(**params) -> SynthBinScene\n\nA seeded pile of industrial parts seen by a depth "
                          "camera [mm], with per-point part labels and poses; what `svkit synth bin` writes.",
                          kThreads, "SynthBinScene (cloud with labels, poses, part_template)")
          .c_str());
  m.def("hardware_threads", &hardware_threads, "Hardware threads available to this process.");
}

}  // namespace
}  // namespace svkit::python

PYBIND11_MODULE(_svkit, m) {
  using namespace svkit::python;
  m.doc() = "svkit: LiDAR surface reconstruction and instance segmentation over numpy arrays (C++ bindings).";
  register_exceptions(m);
  bind_cloud_and_mesh(m);
  bind_stage_results(m);
  bind_method_results(m);
  bind_synth_and_capture(m);
  bind_io(m);
  bind_stages(m);
  bind_methods(m);
}
