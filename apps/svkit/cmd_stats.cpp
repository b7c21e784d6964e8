// svkit stats MESH: topology and quality figures of a triangle mesh (the same
// as svkit/topology.h's mesh_topology): V, E, F, Euler characteristic,
// components, boundary, non-manifold, degenerate, duplicate and inconsistent
// elements, edge lengths, F/V and F/E. With --points CLOUD also the mesh's
// quality against that cloud (svkit/metrics.h's mesh_quality, the figures the
// report of `svkit mesh` gives): coverage per range band, the 3D aspect-ratio
// distribution and the distance of the mesh's vertices to the cloud.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/io.h"
#include "svkit/metrics.h"
#include "svkit/topology.h"

namespace svkit::cli {
namespace {

struct StatsOptions {
  CommonOptions common;
  std::string input;
  bool json = false;
  std::string points;  ///< --points: the cloud the coverage is measured against
  ViewpointOption sensor;
  MeshQualityParams quality;
};

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void run_stats(const StatsOptions& o) {
  const TriangleMesh mesh = read_mesh(o.input, read_options(o.common));
  const MeshTopology t = mesh_topology(mesh);
  std::unique_ptr<MeshQuality> quality;
  if (!o.points.empty()) {
    const PointCloud cloud = read_point_cloud(o.points, read_options(o.common));
    MeshQualityParams qp = o.quality;
    qp.coverage.sensor = o.sensor.resolve(cloud);
    quality = std::make_unique<MeshQuality>(mesh_quality(mesh, cloud.positions, qp));
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["vertices"] = t.vertices;
    j["referenced_vertices"] = t.referenced_vertices;
    j["edges"] = t.edges;
    j["faces"] = t.faces;
    j["euler_characteristic"] = t.euler_characteristic;
    j["connected_components"] = t.connected_components;
    j["boundary_edges"] = t.boundary_edges;
    j["boundary_loops"] = t.boundary_loops;
    j["nonmanifold_edges"] = t.nonmanifold_edges;
    j["nonmanifold_vertices"] = t.nonmanifold_vertices;
    j["degenerate_faces"] = t.degenerate_faces;
    j["duplicate_faces"] = t.duplicate_faces;
    j["inconsistent_edges"] = t.inconsistent_edges;
    // A point cloud (no faces) is no manifold mesh.
    j["clean_manifold"] = t.faces > 0 && t.is_clean_manifold();
    j["edge_length"] = {{"min", t.edge_length_min}, {"mean", t.edge_length_mean}, {"max", t.edge_length_max}};
    j["faces_per_vertex"] = t.faces_per_vertex();
    j["faces_per_edge"] = t.faces_per_edge();
    if (quality) {
      j["points_file"] = o.points;
      j["quality"] = nlohmann::ordered_json::parse(quality->to_json());
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::ostringstream out;
  out << "file                  " << o.input << "\n"
      << "vertices              " << t.vertices << " (" << t.referenced_vertices << " used by faces)\n"
      << "edges                 " << t.edges << "\n"
      << "faces                 " << t.faces << (t.faces == 0 ? " (a point cloud: no faces)" : "") << "\n"
      << "euler characteristic  " << t.euler_characteristic << "\n"
      << "components            " << t.connected_components << "\n"
      << "boundary edges        " << t.boundary_edges << " in " << t.boundary_loops << " loops\n"
      << "non-manifold edges    " << t.nonmanifold_edges << "\n"
      << "non-manifold vertices " << t.nonmanifold_vertices << "\n"
      << "degenerate faces      " << t.degenerate_faces << "\n"
      << "duplicate faces       " << t.duplicate_faces << "\n"
      << "inconsistent edges    " << t.inconsistent_edges << "\n"
      << "clean manifold        " << (t.faces == 0 ? "no (no faces)" : t.is_clean_manifold() ? "yes" : "no") << "\n"
      << "edge length           min " << number(t.edge_length_min) << "  mean " << number(t.edge_length_mean)
      << "  max " << number(t.edge_length_max) << "\n"
      << "faces per vertex      " << number(t.faces_per_vertex()) << "\n"
      << "faces per edge        " << number(t.faces_per_edge()) << "\n";
  if (quality) {
    const MeshCoverage& c = quality->coverage;
    out << "points                " << o.points << "\n"
        << "coverage              " << number(c.share()) << " (" << c.covered << " of " << c.points << " points "
        << number(c.min_range) << "-" << number(c.max_range) << " m within " << number(c.threshold) << " m)\n";
    for (const RangeBand& b : c.bands) {
      if (b.range_max <= c.min_range) continue;
      out << "  band " << number(std::max(b.range_min, c.min_range)) << "-"
          << number(c.max_range > 0.0 ? std::min(b.range_max, c.max_range) : b.range_max) << " m"
          << std::string(b.range_min < 10 ? 8 : 7, ' ') << number(b.share()) << " (" << b.covered << " of "
          << b.points << ")\n";
    }
    const AspectStats& a = quality->aspect;
    out << "aspect ratio          p50 " << number(a.p50) << "  p95 " << number(a.p95) << "  max " << number(a.max)
        << "  share > " << number(a.limit) << ": " << number(a.share_above()) << " (" << a.above_limit << " of "
        << a.faces << " faces)\n";
    const VertexDistances& v = quality->vertex_distance;
    out << "vertex to cloud       p50 " << number(v.p50) << "  p95 " << number(v.p95) << "  max " << number(v.max)
        << " m (" << v.vertices << " vertices)\n";
  }
  std::cout << out.str();
}

}  // namespace

void add_stats_command(CLI::App& app) {
  auto o = std::make_shared<StatsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "stats",
      "Topology and quality of a triangle mesh (PLY, OFF, OBJ): V, E, F, Euler characteristic, components, boundary "
      "edges and loops, non-manifold edges and vertices, degenerate (exact test) and duplicate faces, inconsistently "
      "oriented edges, edge-length min/mean/max, F/V and F/E");
  cmd->add_option("MESH", o->input, "Input mesh")->required();
  add_input_format_option(*cmd, o->common);
  cmd->add_flag("--json", o->json, "Print the figures as JSON on stdout");
  cmd->add_option("--points", o->points,
                  "Point cloud the mesh was made from: adds its coverage (share of the points within --tolerance of "
                  "the mesh, point-to-triangle distance, overall and per --band), the 3D aspect-ratio distribution "
                  "(longest edge / shortest altitude) and the vertices' distances to the cloud");
  cmd->add_option("--tolerance", o->quality.coverage.threshold, "Coverage distance [m]")
      ->default_val(o->quality.coverage.threshold);
  cmd->add_option("--band", o->quality.coverage.band_width, "Range band width [m]")
      ->default_val(o->quality.coverage.band_width);
  cmd->add_option("--min-range", o->quality.coverage.min_range,
                  "Points closer to the sensor are left out of the coverage [m] (returns from the vehicle)")
      ->default_val(o->quality.coverage.min_range);
  cmd->add_option("--max-range", o->quality.coverage.max_range,
                  "Points farther from the sensor are left out of the coverage [m], 0 = none")
      ->default_val(o->quality.coverage.max_range);
  cmd->add_option("--aspect-limit", o->quality.aspect_limit, "Faces above this aspect ratio are counted")
      ->default_val(o->quality.aspect_limit);
  add_viewpoint_option(*cmd, o->sensor, "--sensor", "Sensor position X,Y,Z the ranges are measured from");
  cmd->callback([o] {
    o->sensor.check("--sensor");
    o->quality.validate();
    run_stats(*o);
  });
}

}  // namespace svkit::cli
