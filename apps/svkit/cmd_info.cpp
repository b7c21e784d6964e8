// svkit info FILE: what a point-cloud or mesh file holds: format, encoding,
// fields, stored and finite points, organised size, bounding box, median
// point spacing, faces. For a Velodyne capture (.pcap/.pcapng): the capture
// format, packets by kind, sensor model, frames (one line each), points and
// duration.
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/pcap.h"
#include "svkit/point_cloud.h"
#include "svkit/velodyne.h"

namespace svkit::cli {
namespace {

struct InfoOptions {
  CommonOptions common;
  std::string input;
  bool json = false;
  // Captures.
  CaptureOptions capture;
};

bool is_mesh_format(FileFormat f) { return f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj; }

std::string attributes_of(const PointCloud& c) {
  std::string s;
  auto add = [&](bool has, const char* name) {
    if (!has) return;
    if (!s.empty()) s += ' ';
    s += name;
  };
  add(c.has_normals(), "normals");
  add(c.has_intensity(), "intensity");
  add(c.has_ring(), "ring");
  add(c.has_colors(), "colors");
  add(c.has_labels(), "labels");
  return s.empty() ? "none" : s;
}

std::string vec3(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.6g %.6g %.6g", v.x(), v.y(), v.z());
  return buf;
}

std::string link_name(std::uint32_t lt) {
  switch (lt) {
    case link_type::kEthernet: return "Ethernet";
    case link_type::kLinuxSll: return "Linux cooked (SLL)";
    case link_type::kLinuxSll2: return "Linux cooked (SLL2)";
    case link_type::kRaw: return "raw IP";
    case link_type::kIpv4: return "raw IPv4";
    case link_type::kNull: return "BSD loopback";
    case link_type::kLoop: return "OpenBSD loopback";
    default: return "unsupported";
  }
}

std::string utc(double t) {
  const auto secs = static_cast<std::time_t>(t);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d %02d:%02d:%06.3f UTC", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec + (t - static_cast<double>(secs)));
  return buf;
}

// Streams the whole capture once: frames are decoded, described and dropped.
void run_capture_info(const InfoOptions& o) {
  const VelodyneFrameParams p = capture_params(o.capture);
  VelodyneFrameReader reader(o.input, p);
  struct Row {
    std::size_t index, packets, points;
    double timestamp, span;
    bool complete;
  };
  std::vector<Row> rows;  // a few dozen bytes per frame
  VelodyneFrame f;
  std::size_t complete = 0;
  while (reader.next(f)) {
    rows.push_back({f.index, f.packets, f.cloud.size(), f.timestamp, f.azimuth_span_deg, f.complete});
    complete += f.complete;
  }
  const PcapReader& pcap = reader.pcap();
  const PcapStats& ps = pcap.stats();
  const VelodyneCaptureStats& st = reader.stats();
  const double duration = ps.packets ? ps.last_timestamp - ps.first_timestamp : 0.0;
  std::string format = std::string(to_string(pcap.format())) + (pcap.big_endian() ? ", big-endian" : ", little-endian");
  if (pcap.format() == CaptureFormat::Pcap) format += pcap.nanosecond() ? ", nanosecond" : ", microsecond";
  char product[8];
  std::snprintf(product, sizeof product, "0x%02x", st.product_id);
  char mode[8];
  std::snprintf(mode, sizeof mode, "0x%02x", st.return_mode);
  const std::string calibration = o.capture.calibration.empty() ? "built-in" : o.capture.calibration;
  const std::string summary = capture_summary(st, ps, o.capture.port);

  if (o.json) {
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["format"] = std::string(to_string(pcap.format()));
    j["big_endian"] = pcap.big_endian();
    j["nanosecond"] = pcap.nanosecond();
    j["link_type"] = pcap.link_type();
    j["bytes"] = ps.bytes;
    j["sensor"] = std::string(to_string(st.model));
    j["product_id"] = st.product_id;
    j["return_mode"] = st.return_mode;
    j["calibration"] = calibration;
    j["port"] = o.capture.port;
    j["cut_angle_deg"] = o.capture.cut_angle;
    j["packets"] = {{"total", ps.packets},
                    {"udp", ps.udp},
                    {"data", st.data_packets},
                    {"position", st.position_packets},
                    {"other_udp", st.other_udp},
                    {"not_ipv4", ps.not_ipv4},
                    {"not_udp", ps.not_udp},
                    {"fragments", ps.fragments},
                    {"truncated", ps.truncated},
                    {"malformed", ps.malformed},
                    {"unsupported_link", ps.unsupported_link},
                    {"bad_data", st.bad_packets},
                    {"bad_blocks", st.bad_blocks},
                    {"truncated_records", ps.truncated_records}};
    j["stop_reason"] = ps.stop_reason;
    j["first_bad_packet"] = st.first_bad_packet;
    j["summary"] = summary;
    j["frames_total"] = rows.size();
    j["frames_complete"] = complete;
    j["points"] = st.points;
    j["zero_returns"] = st.zero_returns;
    j["start_time"] = ps.first_timestamp;
    j["duration_s"] = duration;
    nlohmann::ordered_json frames = nlohmann::ordered_json::array();
    for (const Row& r : rows)
      frames.push_back({{"index", r.index},
                        {"timestamp", r.timestamp},
                        {"packets", r.packets},
                        {"points", r.points},
                        {"azimuth_span_deg", r.span},
                        {"complete", r.complete}});
    j["frames"] = std::move(frames);
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::ostringstream out;
  out << "file            " << o.input << "\n"
      << "format          " << format << ", link type " << pcap.link_type() << " (" << link_name(pcap.link_type())
      << "), " << ps.bytes << " bytes\n"
      << "sensor          " << (st.data_packets ? std::string(to_string(st.model)) : std::string("none found"))
      << " (product id " << product << ", return mode " << mode << "), calibration " << calibration << "\n"
      << "packets         " << ps.packets << " (" << st.data_packets << " data on port " << o.capture.port << ", "
      << st.position_packets << " position, " << (ps.packets - st.data_packets - st.position_packets - st.bad_packets)
      << " other, " << st.bad_packets << " bad)\n"
      << "frames          " << rows.size() << " (" << complete << " complete turns), cut at " << o.capture.cut_angle
      << " deg\n"
      << "points          " << st.points << " (" << st.zero_returns << " no-returns dropped)\n";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.3f s", duration);
  out << "duration        " << buf;
  if (ps.packets) out << ", from " << utc(ps.first_timestamp);
  out << "\n"
      << "summary         " << summary << "\n";
  if (!rows.empty()) {
    out << "\n  frame  timestamp [s]        packets  points  sweep [deg]  complete\n";
    for (const Row& r : rows) {
      std::snprintf(buf, sizeof buf, "%7zu  %.6f  %7zu  %6zu  %11.2f  %s\n", r.index, r.timestamp, r.packets, r.points,
                    r.span, r.complete ? "yes" : "no");
      out << buf;
    }
  }
  std::cout << out.str();
}

void run_info(const InfoOptions& o) {
  if (o.common.input_format == "auto" && looks_like_capture(o.input)) {
    run_capture_info(o);
    return;
  }
  FileInfo info;
  const PointCloud cloud = read_point_cloud(o.input, read_options(o.common), &info);
  const BoundingBox box = bounding_box(cloud.positions);
  const NeighborIndex index(cloud.positions);
  const double spacing = median_spacing(index);
  const bool mesh_file = is_mesh_format(info.format);
  // The organised size is taken from the cloud (0 x 0 when unorganised): a PCD
  // header says WIDTH N HEIGHT 1 for an unorganised cloud.

  if (o.json) {
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["format"] = std::string(to_string(info.format));
    j["encoding"] = info.encoding;
    j["fields"] = info.fields;
    j["stored_points"] = info.stored_points;
    j["finite_points"] = cloud.size();
    j["organised"] = cloud.is_organised();
    j["width"] = cloud.width;
    j["height"] = cloud.height;
    j["attributes"] = attributes_of(cloud);
    j["sensor_origin"] = cloud.sensor_origin ? to_json(*cloud.sensor_origin) : nlohmann::ordered_json(nullptr);
    if (box.empty) {
      j["bounding_box"] = nullptr;
    } else {
      j["bounding_box"] = {{"min", to_json(box.min)}, {"max", to_json(box.max)}, {"size", to_json(box.max - box.min)}};
    }
    j["median_spacing"] = spacing;
    if (mesh_file) j["faces"] = info.faces;
    std::cout << j.dump(2) << "\n";
    return;
  }

  std::ostringstream out;
  std::string fields;
  for (const auto& f : info.fields) fields += (fields.empty() ? "" : " ") + f;
  out << "file            " << o.input << "\n"
      << "format          " << to_string(info.format) << "\n"
      << "encoding        " << info.encoding << "\n"
      << "fields          " << fields << "\n"
      << "attributes      " << attributes_of(cloud) << "\n"
      << "stored points   " << info.stored_points << "\n"
      << "finite points   " << cloud.size() << "\n"
      << "organised       ";
  if (cloud.is_organised()) {
    out << cloud.width << " x " << cloud.height << "\n";
  } else {
    out << "no\n";
  }
  if (cloud.sensor_origin) out << "sensor origin   " << vec3(*cloud.sensor_origin) << "\n";
  if (box.empty) {
    out << "bounding box    empty\n";
  } else {
    out << "bounding box    min " << vec3(box.min) << "\n"
        << "                max " << vec3(box.max) << "\n"
        << "                size " << vec3(box.max - box.min) << "\n";
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", spacing);
  out << "median spacing  " << buf << " (nearest-neighbour distance, input units)\n";
  if (mesh_file) out << "faces           " << info.faces << "\n";
  std::cout << out.str();
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Describe a point-cloud or mesh file: format, fields, point counts, "
                                             "organised size, bounding box, median spacing, faces; or a Velodyne "
                                             "capture (.pcap/.pcapng): packets, sensor, frames, points, duration");
  cmd->add_option("FILE", o->input, "Input point cloud, mesh, or Velodyne capture (.pcap/.pcapng)")->required();
  add_input_format_option(*cmd, o->common);
  cmd->add_flag("--json", o->json, "Print the description as JSON on stdout");
  add_capture_options(*cmd, o->capture, false);
  cmd->callback([o] { run_info(*o); });
}

}  // namespace svkit::cli
