// svkit stats MESH: topology and quality figures of a triangle mesh (the same
// as svkit/topology.h's mesh_topology): V, E, F, Euler characteristic,
// components, boundary, non-manifold, degenerate, duplicate and inconsistent
// elements, edge lengths, F/V and F/E.
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/io.h"
#include "svkit/topology.h"

namespace svkit::cli {
namespace {

struct StatsOptions {
  CommonOptions common;
  std::string input;
  bool json = false;
};

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void run_stats(const StatsOptions& o) {
  const TriangleMesh mesh = read_mesh(o.input, read_options(o.common));
  const MeshTopology t = mesh_topology(mesh);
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
  cmd->callback([o] { run_stats(*o); });
}

}  // namespace svkit::cli
