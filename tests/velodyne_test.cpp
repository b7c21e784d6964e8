// Velodyne decoding (velodyne.h): calibration files against the built-in
// tables and against each other, the real HDL-32E frame of data/ encoded into
// packets and decoded back (within the sensor's 2 mm / 0.01 degree
// resolution), frame splitting, VLP-16 azimuth interpolation recomputed here
// from the manual's timing, bad packets skipped with counts.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/velodyne.h"
#include "test_support.h"

namespace svkit {
namespace {

using Bytes = std::vector<std::uint8_t>;
constexpr double kPi = std::numbers::pi;

// The sensor's resolutions: distances in 2 mm units, azimuths in 0.01 degree.
// Rounding to them errs by at most half a unit; float32 storage of the frame
// adds ~1e-5 m at 80 m.
constexpr double kRangeTol = 0.001 + 2e-5;
constexpr double kAzimuthTolDeg = 0.005 + 1e-5;

std::span<const std::uint8_t> as_bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

std::string read_text(const std::filesystem::path& p) { return test::read_file(p); }

const PointCloud& frame_a() {
  static const PointCloud c = read_point_cloud(test::data_path("lidar/251370668.pcd"));
  return c;
}
const PointCloud& frame_b() {
  static const PointCloud c = read_point_cloud(test::data_path("lidar/251371071.pcd"));
  return c;
}

double azimuth_deg(const Eigen::Vector3d& p) {
  double a = std::atan2(-p.y(), p.x()) * 180.0 / kPi;
  return a < 0 ? a + 360.0 : a;
}
double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b + 540.0, 360.0) - 180.0;
  return std::abs(d);
}

// ------------------------------------------------------------------ calibration

TEST(VelodyneCalibration, BuiltInHdl32eEqualsTheRosFileOfData) {
  const VelodyneCalibration file = read_calibration(test::data_path("calib/32db.yaml"));
  const VelodyneCalibration def = default_calibration(VelodyneModel::Hdl32e);
  ASSERT_EQ(file.size(), 32u);
  ASSERT_EQ(def.size(), 32u);
  EXPECT_DOUBLE_EQ(file.distance_resolution, 0.002);
  for (std::size_t i = 0; i < 32; ++i) {
    EXPECT_EQ(file.lasers[i].laser_id, static_cast<int>(i));
    EXPECT_NEAR(file.lasers[i].elevation_deg, def.lasers[i].elevation_deg, 1e-12) << i;
    EXPECT_EQ(file.lasers[i].azimuth_offset_deg, 0.0);
  }
  // The HDL-32E's range: -30.67 to +10.67 degrees (the file's values are
  // rounded to 1e-7 degree).
  EXPECT_NEAR(def.lasers[0].elevation_deg, -30.67, 1e-6);
  EXPECT_NEAR(def.lasers[31].elevation_deg, 10.67, 1e-6);
}

TEST(VelodyneCalibration, RingsAreTheElevationRanks) {
  const VelodyneCalibration c = default_calibration(VelodyneModel::Hdl32e);
  const std::vector<std::uint16_t> ring = c.rings();
  for (std::size_t i = 0; i < 32; ++i)
    for (std::size_t j = 0; j < 32; ++j)
      if (c.lasers[i].elevation_deg < c.lasers[j].elevation_deg) {
        EXPECT_LT(ring[i], ring[j]);
      }
  EXPECT_EQ(ring[0], 0);    // -30.67
  EXPECT_EQ(ring[1], 16);   // -9.33: above the 16 lasers from -30.67 to -10.67
  EXPECT_EQ(ring[31], 31);  // +10.67
  const VelodyneCalibration v = default_calibration(VelodyneModel::Vlp16);
  const std::vector<std::uint16_t> vr = v.rings();
  EXPECT_EQ(vr[0], 0);   // -15
  EXPECT_EQ(vr[1], 8);   // +1
  EXPECT_EQ(vr[15], 15); // +15
  EXPECT_EQ(v.lasers[14].elevation_deg, -1.0);
}

std::string block_style_yaml(const VelodyneCalibration& c) {
  std::ostringstream y;
  y.precision(17);
  y << "# block style, comments, extra keys\nnum_lasers: " << c.size() << "\ndistance_resolution: 0.002\nlasers:\n";
  for (const auto& l : c.lasers) {
    y << "  - laser_id: " << l.laser_id << "   # id\n"
      << "    rot_correction: " << l.azimuth_offset_deg * kPi / 180.0 << "\n"
      << "    vert_correction: " << l.elevation_deg * kPi / 180.0 << "\n"
      << "    dist_correction: " << l.distance_offset << "\n"
      << "    min_intensity: 0\n";
  }
  return y.str();
}

TEST(VelodyneCalibration, BlockStyleYamlEqualsFlowStyle) {
  const VelodyneCalibration flow = read_calibration(test::data_path("calib/32db.yaml"));
  const VelodyneCalibration block = parse_calibration_yaml(block_style_yaml(flow));
  ASSERT_EQ(block.size(), flow.size());
  for (std::size_t i = 0; i < flow.size(); ++i)
    EXPECT_NEAR(block.lasers[i].elevation_deg, flow.lasers[i].elevation_deg, 1e-12);
}

// Velodyne's db.xml layout (boost serialization), 64 entries of which the
// last 32 are disabled, as in the HDL-32E's db file; angles in degrees,
// lengths in centimetres.
std::string db_xml(const VelodyneCalibration& c, double dist_cm, double voff_cm, double hoff_cm, double rot_deg) {
  std::ostringstream x;
  x.precision(17);
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"yes\" ?>\n<!DOCTYPE boost_serialization>\n"
       "<boost_serialization signature=\"serialization::archive\" version=\"4\">\n"
       "<DB class_id=\"0\" tracking_level=\"0\" version=\"0\">\n\t<distLSB_>0.2</distLSB_>\n"
       "\t<!-- comment > with a bracket -->\n\t<enabled_ class_id=\"6\"><count>64</count>\n";
  for (int i = 0; i < 64; ++i) x << "\t\t<item>" << (i < 32 ? 1 : 0) << "</item>\n";
  x << "\t</enabled_>\n\t<points_ class_id=\"8\" tracking_level=\"0\" version=\"0\"><count>64</count><item_version>1</item_version>\n";
  for (int i = 0; i < 64; ++i) {
    const double el = i < 32 ? c.lasers[static_cast<std::size_t>(i)].elevation_deg : 0.0;
    x << "\t\t<item class_id=\"9\" tracking_level=\"0\" version=\"1\"><px class_id=\"10\" tracking_level=\"0\" version=\"1\">\n"
      << "\t\t\t<id_>" << i << "</id_>\n\t\t\t<rotCorrection_>" << rot_deg << "</rotCorrection_>\n"
      << "\t\t\t<vertCorrection_>" << el << "</vertCorrection_>\n"
      << "\t\t\t<distCorrection_>" << dist_cm << "</distCorrection_>\n\t\t\t<distCorrectionX_>0</distCorrectionX_>\n"
      << "\t\t\t<vertOffsetCorrection_>" << voff_cm << "</vertOffsetCorrection_>\n"
      << "\t\t\t<horizOffsetCorrection_>" << hoff_cm << "</horizOffsetCorrection_>\n"
      << "\t\t\t<focalDistance_>0</focalDistance_><focalSlope_>0</focalSlope_>\n\t\t</px></item>\n";
  }
  x << "\t</points_>\n</DB>\n</boost_serialization>\n";
  return x.str();
}

TEST(VelodyneCalibration, XmlDbEqualsTheYamlAndConvertsUnits) {
  const VelodyneCalibration def = default_calibration(VelodyneModel::Hdl32e);
  const VelodyneCalibration x = parse_calibration(db_xml(def, 0, 0, 0, 0), "db.xml");
  ASSERT_EQ(x.size(), 32u);  // disabled lasers dropped
  EXPECT_NEAR(x.distance_resolution, 0.002, 1e-15);
  for (std::size_t i = 0; i < 32; ++i) EXPECT_NEAR(x.lasers[i].elevation_deg, def.lasers[i].elevation_deg, 1e-12);
  const VelodyneCalibration y = parse_calibration_xml(db_xml(def, 120.0, 2.5, -3.0, 1.5), "db.xml");
  EXPECT_NEAR(y.lasers[5].distance_offset, 1.2, 1e-12);
  EXPECT_NEAR(y.lasers[5].vertical_offset, 0.025, 1e-12);
  EXPECT_NEAR(y.lasers[5].horizontal_offset, -0.03, 1e-12);
  EXPECT_NEAR(y.lasers[5].azimuth_offset_deg, 1.5, 1e-12);
}

void expect_format_error(const std::string& text, const std::string& needle) {
  try {
    (void)parse_calibration(text, "calib");
    ADD_FAILURE() << "no error, expected: " << needle;
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("calib"), std::string::npos) << e.what();
  }
}

TEST(VelodyneCalibration, BadFilesGiveMessagesWithLines) {
  const std::string good = read_text(test::data_path("calib/32db.yaml"));
  expect_format_error("hello: world\n", "no 'lasers:' list");
  expect_format_error("lasers:\n- {laser_id: 0, rot_correction: 0.0}\n", "line 2: laser 0 has no vert_correction");
  expect_format_error("lasers:\n- {laser_id: 0, vert_correction: abc}\n", "vert_correction 'abc' is not a finite number");
  expect_format_error("lasers:\n- {laser_id: 0, vert_correction: 0.1\n", "unbalanced braces");
  expect_format_error("lasers:\n\t- {laser_id: 0}\n", "tab in the indentation");
  std::string dup = good;
  dup.replace(dup.find("laser_id: 1,"), 12, "laser_id: 0,");
  expect_format_error(dup, "appears twice");
  std::string num = good;
  num.replace(num.find("num_lasers: 32"), 14, "num_lasers: 31");
  expect_format_error(num, "num_lasers '31' but 32 laser entries");
  // 8 lasers parse but no sensor has 8.
  std::string eight = "lasers:\n";
  for (int i = 0; i < 8; ++i) eight += "- {laser_id: " + std::to_string(i) + ", vert_correction: 0.0}\n";
  expect_format_error(eight, "8 lasers");
  expect_format_error("<DB><points_><item><px><id_>0</id_></px></item></points_>", "not closed");
  expect_format_error("<a><b></a>", "</a> closes <b>");
  expect_format_error("<boost_serialization><x/></boost_serialization>", "no <DB>");
  EXPECT_THROW((void)read_calibration("/nonexistent/db.yaml"), IoError);
}

// Random edits of both formats: parsing either succeeds with a valid
// calibration or throws FormatError, nothing else.
TEST(VelodyneCalibration, RandomCorruptionGivesFormatErrorsOnly) {
  std::mt19937 rng(11);
  const std::vector<std::string> sources = {read_text(test::data_path("calib/32db.yaml")),
                                            db_xml(default_calibration(VelodyneModel::Hdl32e), 0, 0, 0, 0)};
  const std::string alphabet = "{}[]<>/:,-# \n\t'\"0123456789.eE_ax";
  for (const std::string& src : sources) {
    for (int trial = 0; trial < 300; ++trial) {
      std::string t = src;
      for (int e = 0; e < 1 + static_cast<int>(rng() % 6); ++e) {
        const std::size_t at = rng() % t.size();
        const char ch = alphabet[rng() % alphabet.size()];
        switch (rng() % 3) {
          case 0: t[at] = ch; break;
          case 1: t.insert(at, 1, ch); break;
          default: t.erase(at, 1 + rng() % 20); break;
        }
      }
      try {
        const VelodyneCalibration c = parse_calibration(t, "fuzz");
        EXPECT_NO_THROW(c.validate());
      } catch (const FormatError&) {
      }
    }
  }
}

// ------------------------------------------------------------------ HDL-32E: the real frame

struct Capture {
  std::string bytes;
  std::size_t data_packets = 0;
  std::size_t position_packets = 0;
};

// Frames of data/ (HDL-32E revolutions stored firing by firing) as one
// capture: position packets every 25 data packets; `extra` adds other traffic
// (TCP, ARP, UDP to port 9999, an IPv4 fragment) and a last data packet cut short.
Capture encode_frames(const std::vector<const PointCloud*>& frames, const PcapWriterOptions& pcap = {},
                      bool extra = true) {
  const VelodyneCalibration cal = default_calibration(VelodyneModel::Hdl32e);
  std::ostringstream out;
  Capture c;
  {
    VelodyneCaptureParams p;
    p.pcap = pcap;
    p.position_every = 25;
    VelodyneCaptureWriter w(out, p);
    std::size_t n = 0;
    for (const PointCloud* f : frames) {
      for (const VelodyneFiringData& fd : firings_from_ordered_frame(*f, cal)) {
        w.add(fd);
        if (extra && ++n % 500 == 0) {
          PcapWriter& pw = w.pcap();
          const Bytes junk(60, 0xAB);
          Bytes tcp = pw.udp_frame({{10, 0, 0, 1}, 80}, {{10, 0, 0, 2}, 2368}, junk);
          const std::size_t ip = pcap.link_type == link_type::kEthernet ? 14 : pcap.link_type == link_type::kLinuxSll ? 16 : 0;
          tcp[ip + 9] = 6;  // protocol TCP
          pw.write_packet(w.time(), tcp);
          Bytes frag = pw.udp_frame({{10, 0, 0, 1}, 2368}, {{10, 0, 0, 2}, 2368}, junk);
          frag[ip + 6] = 0x20;  // more fragments
          pw.write_packet(w.time(), frag);
          pw.write_udp(w.time(), {{10, 0, 0, 1}, 5000}, {{10, 0, 0, 2}, 9999}, junk);
          if (pcap.link_type == link_type::kEthernet) {
            Bytes arp(42, 0);
            arp[12] = 0x08, arp[13] = 0x06;
            pw.write_packet(w.time(), arp);
          }
        }
      }
    }
    w.finish();
    c.data_packets = w.packets();
    c.position_packets = p.position_every ? w.packets() / p.position_every : 0;
  }
  c.bytes = out.str();
  if (extra) {
    // One more data packet, cut in the middle: an interrupted recording.
    std::ostringstream tail;
    PcapWriterOptions o = pcap;
    PcapWriter w(tail, o);
    std::vector<VelodyneFiringData> fd(12);
    const Bytes packet = encode_velodyne_packet(VelodyneModel::Hdl32e, fd, 0);
    w.write_udp(2e9, {{192, 168, 1, 201}, 2368}, {{255, 255, 255, 255}, 2368}, packet);
    const std::size_t header = pcap.format == CaptureFormat::Pcap ? 24 : 60;
    const std::string rec = tail.str().substr(header);
    c.bytes += rec.substr(0, rec.size() / 2);
  }
  return c;
}

std::vector<VelodyneFrame> read_all(const std::string& bytes, const VelodyneFrameParams& p,
                                    VelodyneCaptureStats* stats = nullptr, PcapStats* pstats = nullptr) {
  VelodyneFrameReader r(as_bytes(bytes), p);
  std::vector<VelodyneFrame> frames;
  VelodyneFrame f;
  while (r.next(f)) frames.push_back(std::move(f));
  if (stats) *stats = r.stats();
  if (pstats) *pstats = r.pcap().stats();
  return frames;
}

// The frame's points that are returns, in file order.
std::vector<std::size_t> returns_of(const PointCloud& c) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.positions[i].norm() > 0.0) idx.push_back(i);
  return idx;
}

void expect_same_points(const PointCloud& decoded, const PointCloud& original) {
  const VelodyneCalibration cal = default_calibration(VelodyneModel::Hdl32e);
  const std::vector<std::uint16_t> rings = cal.rings();
  const std::vector<std::size_t> ret = returns_of(original);
  ASSERT_EQ(decoded.size(), ret.size());
  ASSERT_EQ(decoded.intensity.size(), decoded.size());
  ASSERT_EQ(decoded.ring.size(), decoded.size());
  double worst_range = 0, worst_az = 0, worst_el = 0;
  for (std::size_t i = 0; i < ret.size(); ++i) {
    const std::size_t k = original.index_in_file(ret[i]);
    const Eigen::Vector3d& o = original.positions[ret[i]];
    const Eigen::Vector3d& d = decoded.positions[i];
    const std::size_t laser = k % 32;
    worst_range = std::max(worst_range, std::abs(d.norm() - o.norm()));
    worst_az = std::max(worst_az, angle_diff_deg(azimuth_deg(d), azimuth_deg(o)));
    const double el = std::asin(d.z() / d.norm()) * 180.0 / kPi;
    worst_el = std::max(worst_el, std::abs(el - cal.lasers[laser].elevation_deg));
    ASSERT_EQ(decoded.ring[i], rings[laser]) << i;
    ASSERT_EQ(decoded.intensity[i], original.intensity[ret[i]]) << i;
  }
  EXPECT_LE(worst_range, kRangeTol);
  EXPECT_LE(worst_az, kAzimuthTolDeg);
  EXPECT_LE(worst_el, 1e-9);
}

TEST(VelodyneHdl32e, RealFrameComesBackWithinTheSensorResolution) {
  const Capture cap = encode_frames({&frame_a()});
  VelodyneFrameParams p;
  p.cut_angle_deg = 270.0;  // the frame was cut there: it starts at 270.07 degrees
  VelodyneCaptureStats s;
  PcapStats ps;
  const std::vector<VelodyneFrame> frames = read_all(cap.bytes, p, &s, &ps);
  ASSERT_EQ(frames.size(), 1u);
  const VelodyneFrame& f = frames[0];
  EXPECT_EQ(f.index, 0u);
  EXPECT_TRUE(f.complete);
  EXPECT_EQ(f.firings, 2159u + (12 - 2159 % 12));  // with the padding firings of the last packet
  EXPECT_EQ(f.packets, cap.data_packets);
  EXPECT_NEAR(f.start_azimuth_deg, 270.07, 1e-9);
  EXPECT_GT(f.azimuth_span_deg, 359.0);
  EXPECT_NEAR(f.timestamp, 1.7e9 + 552.96e-6, 1e-6);
  EXPECT_NEAR(f.end_timestamp - f.timestamp, (cap.data_packets - 1) * 552.96e-6, 1e-6);
  expect_same_points(f.cloud, frame_a());
  // Everything else was counted, nothing silently lost.
  EXPECT_EQ(s.model, VelodyneModel::Hdl32e);
  EXPECT_EQ(s.product_id, 0x21);
  EXPECT_EQ(s.data_packets, cap.data_packets);
  EXPECT_EQ(s.position_packets, cap.position_packets);
  EXPECT_EQ(s.zero_returns, 5032u + 32u * (12 - 2159 % 12));
  EXPECT_EQ(s.points, frame_a().size() - 5032u);
  EXPECT_EQ(s.bad_packets, 0u);
  EXPECT_EQ(s.other_udp, 4u);
  EXPECT_EQ(s.other_ports.at(9999), 4u);
  EXPECT_EQ(ps.not_udp, 4u);
  EXPECT_EQ(ps.fragments, 4u);
  EXPECT_EQ(ps.not_ipv4, 4u);  // ARP
  EXPECT_EQ(ps.truncated_records, 1u);
}

TEST(VelodyneHdl32e, PcapngBigEndianAndCookedCapturesDecodeTheSame) {
  VelodyneFrameParams p;
  p.cut_angle_deg = 270.0;
  const std::vector<VelodyneFrame> ref = read_all(encode_frames({&frame_b()}).bytes, p);
  ASSERT_EQ(ref.size(), 1u);
  for (const auto& [format, big, ns, link] :
       {std::tuple{CaptureFormat::PcapNg, false, false, link_type::kEthernet},
        std::tuple{CaptureFormat::PcapNg, true, true, link_type::kEthernet},
        std::tuple{CaptureFormat::Pcap, true, false, link_type::kEthernet},
        std::tuple{CaptureFormat::Pcap, true, true, link_type::kLinuxSll},
        std::tuple{CaptureFormat::Pcap, false, false, link_type::kRaw}}) {
    PcapWriterOptions o;
    o.format = format;
    o.big_endian = big;
    o.nanosecond = ns;
    o.link_type = link;
    const std::vector<VelodyneFrame> got = read_all(encode_frames({&frame_b()}, o).bytes, p);
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(got[0].cloud.size(), ref[0].cloud.size());
    EXPECT_EQ(got[0].cloud.positions, ref[0].cloud.positions);
    EXPECT_EQ(got[0].cloud.ring, ref[0].cloud.ring);
    EXPECT_NEAR(got[0].timestamp, ref[0].timestamp, 1e-6);
  }
  expect_same_points(ref[0].cloud, frame_b());
}

TEST(VelodyneHdl32e, FramesSplitWhereTheAzimuthWraps) {
  const Capture cap = encode_frames({&frame_a(), &frame_b(), &frame_a()}, {}, false);
  VelodyneFrameParams p;
  p.cut_angle_deg = 270.0;
  const std::vector<VelodyneFrame> frames = read_all(cap.bytes, p);
  ASSERT_EQ(frames.size(), 3u);
  expect_same_points(frames[0].cloud, frame_a());
  expect_same_points(frames[1].cloud, frame_b());
  expect_same_points(frames[2].cloud, frame_a());
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(frames[i].index, i);
    EXPECT_TRUE(frames[i].complete) << i;  // the last ends 0.13 degree before the cut
    if (i) {
      // About 0.1 s per revolution (10 Hz): 180 packets of 552.96 us.
      EXPECT_NEAR(frames[i].timestamp - frames[i - 1].timestamp, frames[i - 1].firings * 46.08e-6, 600e-6);
      EXPECT_NEAR(frames[i].timestamp - frames[i - 1].timestamp, 0.1, 0.002);
    }
  }
  // The default cut at 0 degrees (forward): four frames, partial at both
  // ends, the same points in all; each frame's firings stay within one turn.
  const std::vector<VelodyneFrame> zero = read_all(cap.bytes, {});
  ASSERT_EQ(zero.size(), 4u);
  std::size_t total = 0;
  for (const auto& f : zero) {
    total += f.cloud.size();
    EXPECT_LT(f.azimuth_span_deg, 360.0);
  }
  EXPECT_EQ(total, frames[0].cloud.size() + frames[1].cloud.size() + frames[2].cloud.size());
  EXPECT_FALSE(zero.front().complete);
  EXPECT_TRUE(zero[1].complete);
  EXPECT_TRUE(zero[2].complete);
  EXPECT_FALSE(zero.back().complete);
  EXPECT_LT(zero[1].start_azimuth_deg, 0.2);
  for (const auto& pt : zero[1].cloud.positions) EXPECT_TRUE(std::isfinite(azimuth_deg(pt)));
}

TEST(VelodyneHdl32e, StuckAzimuthIsSplitByThePacketCap) {
  std::ostringstream out;
  {
    VelodyneCaptureWriter w(out);
    VelodyneFiringData f;
    f.azimuth = 12345;
    f.distance[3] = 1000;
    for (int i = 0; i < 12 * 50; ++i) w.add(f);
  }
  VelodyneFrameParams p;
  p.max_frame_packets = 10;
  VelodyneCaptureStats s;
  const std::vector<VelodyneFrame> frames = read_all(out.str(), p, &s);
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(s.forced_splits, 5u);
  for (const auto& f : frames) {
    EXPECT_EQ(f.packets, 10u);
    EXPECT_EQ(f.cloud.size(), 120u);
    EXPECT_FALSE(f.complete);
  }
}

// ------------------------------------------------------------------ bad input

Bytes hdl_packet(std::uint16_t azimuth, std::uint16_t step, std::uint8_t product = 0x21) {
  std::vector<VelodyneFiringData> fd(12);
  for (std::size_t b = 0; b < 12; ++b) {
    fd[b].azimuth = static_cast<std::uint16_t>((azimuth + step * b) % 36000);
    for (std::size_t l = 0; l < 32; ++l) fd[b].distance[l] = static_cast<std::uint16_t>(1000 + l);
  }
  Bytes p = encode_velodyne_packet(VelodyneModel::Hdl32e, fd, 0);
  p[1205] = product;
  return p;
}

TEST(VelodyneBadInput, CorruptPacketsAreSkippedWithCountsAndProcessingGoesOn) {
  std::ostringstream out;
  PcapWriter w(out);
  const UdpEndpoint src{{192, 168, 1, 201}, 2368}, dst{{255, 255, 255, 255}, 2368};
  double t = 1.0;
  std::uint16_t az = 0;
  const auto good = [&] {
    w.write_udp(t += 0.001, src, dst, hdl_packet(az, 17));
    az = static_cast<std::uint16_t>((az + 17 * 12) % 36000);
  };
  for (int i = 0; i < 20; ++i) good();
  Bytes half = hdl_packet(az, 17);
  for (std::size_t b = 0; b < 12; b += 2) half[100 * b] = 0;  // flag of every other block destroyed
  w.write_udp(t += 0.001, src, dst, half);
  az = static_cast<std::uint16_t>((az + 17 * 12) % 36000);
  Bytes dead = hdl_packet(az, 17);
  for (std::size_t b = 0; b < 12; ++b) dead[100 * b + 3] = 0xFF;  // azimuth >= 36000
  w.write_udp(t += 0.001, src, dst, dead);
  w.write_udp(t += 0.001, src, dst, Bytes(512, 0));                 // wrong size on the data port
  for (int i = 0; i < 200; ++i) good();                              // wraps: two frames
  VelodyneCaptureStats s;
  const std::vector<VelodyneFrame> frames = read_all(out.str(), {}, &s);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(s.data_packets, 221u);
  EXPECT_EQ(s.bad_packets, 2u);
  EXPECT_EQ(s.bad_blocks, 6u);  // of decoded packets; the dead one is a bad packet
  EXPECT_NE(s.first_bad_packet.find("packet 21"), std::string::npos) << s.first_bad_packet;
  EXPECT_NE(s.first_bad_packet.find("0xEEFF"), std::string::npos) << s.first_bad_packet;
  EXPECT_EQ(frames[0].cloud.size() + frames[1].cloud.size(), (220u * 12u + 6u) * 32u);
}

TEST(VelodyneBadInput, NoVelodyneTrafficGivesNoFramesAndTheSeenPorts) {
  std::ostringstream out;
  PcapWriter w(out);
  for (int i = 0; i < 5; ++i) w.write_udp(1.0 + i, {{10, 0, 0, 1}, 53}, {{10, 0, 0, 2}, 53}, Bytes(40, 1));
  w.write_udp(9.0, {{10, 0, 0, 1}, 8308}, {{10, 0, 0, 2}, 8308}, Bytes(512, 0));
  VelodyneCaptureStats s;
  EXPECT_TRUE(read_all(out.str(), {}, &s).empty());
  EXPECT_EQ(s.data_packets, 0u);
  EXPECT_EQ(s.position_packets, 1u);
  EXPECT_EQ(s.other_ports.at(53), 5u);
  // The same traffic on another data port is found with that port.
  VelodyneFrameParams p;
  p.port = 53;
  VelodyneCaptureStats s53;
  EXPECT_TRUE(read_all(out.str(), p, &s53).empty());
  EXPECT_EQ(s53.bad_packets, 5u);
  EXPECT_NE(s53.first_bad_packet.find("40 bytes"), std::string::npos) << s53.first_bad_packet;
}

TEST(VelodyneBadInput, UnsupportedProductIsNamedUnlessForced) {
  std::ostringstream out;
  PcapWriter w(out);
  for (int i = 0; i < 3; ++i)
    w.write_udp(1.0 + i, {{10, 0, 0, 1}, 2368}, {{10, 0, 0, 2}, 2368}, hdl_packet(100 * static_cast<std::uint16_t>(i), 1, 0x28));
  VelodyneCaptureStats s;
  EXPECT_TRUE(read_all(out.str(), {}, &s).empty());
  EXPECT_EQ(s.bad_packets, 3u);
  EXPECT_NE(s.first_bad_packet.find("VLP-32C"), std::string::npos) << s.first_bad_packet;
  VelodyneFrameParams p;
  p.model = VelodyneModel::Hdl32e;
  const std::vector<VelodyneFrame> forced = read_all(out.str(), p, &s);
  ASSERT_EQ(forced.size(), 1u);
  EXPECT_EQ(forced[0].cloud.size(), 3u * 12u * 32u);
}

TEST(VelodyneBadInput, BadParamsThrow) {
  VelodyneFrameParams p;
  p.cut_angle_deg = 360.0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = {};
  p.max_frame_packets = 0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = {};
  p.model = VelodyneModel::Vlp16;
  p.calibration = default_calibration(VelodyneModel::Hdl32e);
  EXPECT_THROW(p.validate(), InvalidArgument);
  EXPECT_THROW(VelodyneDecoder(VelodyneModel::Auto), InvalidArgument);
  EXPECT_THROW((void)parse_velodyne_model("hdl64"), InvalidArgument);
  EXPECT_EQ(parse_velodyne_model("HDL-32E"), VelodyneModel::Hdl32e);
  EXPECT_EQ(parse_velodyne_model("vlp-16"), VelodyneModel::Vlp16);
  std::vector<VelodyneFiringData> eleven(11);
  EXPECT_THROW((void)encode_velodyne_packet(VelodyneModel::Hdl32e, eleven, 0), InvalidArgument);
}

// Random corruption of a real capture: frames still come out, never a crash.
TEST(VelodyneBadInput, RandomCorruptionOfARealCapture) {
  const std::string clean = encode_frames({&frame_a()}, {}, false).bytes;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 30; ++trial) {
    std::string b = clean;
    for (int e = 0; e < 50; ++e) b[rng() % b.size()] = static_cast<char>(rng());
    try {
      VelodyneFrameReader r(as_bytes(b), {});
      VelodyneFrame f;
      std::size_t points = 0;
      while (r.next(f)) {
        points += f.cloud.size();
        ASSERT_EQ(f.cloud.ring.size(), f.cloud.size());
        for (const auto& p : f.cloud.positions) ASSERT_TRUE(p.allFinite());
      }
      EXPECT_LE(points, 180u * 384u);
    } catch (const FormatError&) {
    }
  }
}

// ------------------------------------------------------------------ VLP-16

// Azimuth of each VLP-16 return per the user manual: laser l of firing s in
// block b fires (l x 2.304 + s x 55.296) us after the block's start; the
// azimuth advances linearly to the next block's.
TEST(VelodyneVlp16, TwoFiringsPerBlockWithInterpolatedAzimuths) {
  std::vector<VelodyneFiringData> fd(24);
  const int base = 1000, step = 40;  // 0.4 degree per block: 20 Hz
  for (std::size_t b = 0; b < 12; ++b)
    for (std::size_t s = 0; s < 2; ++s) {
      VelodyneFiringData& f = fd[2 * b + s];
      f.azimuth = static_cast<std::uint16_t>(base + step * static_cast<int>(b));
      for (std::size_t l = 0; l < 16; ++l) {
        f.distance[l] = static_cast<std::uint16_t>(5000 + 100 * l + 7 * s + b);
        f.intensity[l] = static_cast<std::uint8_t>(10 * l + s);
      }
    }
  std::ostringstream out;
  {
    PcapWriter w(out);
    w.write_udp(5.0, {{10, 0, 0, 1}, 2368}, {{10, 0, 0, 2}, 2368}, encode_velodyne_packet(VelodyneModel::Vlp16, fd, 777));
  }
  VelodyneCaptureStats st;
  const std::vector<VelodyneFrame> frames = read_all(out.str(), {}, &st);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(st.model, VelodyneModel::Vlp16);
  EXPECT_EQ(frames[0].sensor_time_us, 777u);
  EXPECT_EQ(frames[0].firings, 24u);
  const PointCloud& c = frames[0].cloud;
  ASSERT_EQ(c.size(), 12u * 32u);
  const VelodyneCalibration cal = default_calibration(VelodyneModel::Vlp16);
  const std::vector<std::uint16_t> rings = cal.rings();
  std::size_t i = 0;
  for (std::size_t b = 0; b < 12; ++b)
    for (std::size_t s = 0; s < 2; ++s)
      for (std::size_t l = 0; l < 16; ++l, ++i) {
        const double t_us = static_cast<double>(l) * 2.304 + static_cast<double>(s) * 55.296;
        const double want_az = (base + step * static_cast<double>(b) + step * t_us / 110.592) / 100.0;
        const Eigen::Vector3d& p = c.positions[i];
        EXPECT_NEAR(azimuth_deg(p), want_az, 1e-9) << b << " " << s << " " << l;
        EXPECT_NEAR(p.norm(), 0.002 * (5000 + 100 * l + 7 * s + b), 1e-9);
        EXPECT_NEAR(std::asin(p.z() / p.norm()) * 180.0 / kPi, cal.lasers[l].elevation_deg, 1e-9);
        EXPECT_EQ(c.ring[i], rings[l]);
        EXPECT_EQ(c.intensity[i], static_cast<float>(10 * l + s));
      }
}

TEST(VelodyneVlp16, WrapBetweenTheTwoFiringsOfABlockSplitsThere) {
  std::vector<VelodyneFiringData> fd(24);
  for (std::size_t b = 0; b < 12; ++b)
    for (std::size_t s = 0; s < 2; ++s) {
      fd[2 * b + s].azimuth = static_cast<std::uint16_t>((35900 + 40 * b) % 36000);
      fd[2 * b + s].distance.fill(3000);
    }
  // Block 2 starts at 359.80 degrees: its second firing is at 360.00 = 0.
  std::ostringstream out;
  {
    PcapWriter w(out);
    w.write_udp(5.0, {{10, 0, 0, 1}, 2368}, {{10, 0, 0, 2}, 2368}, encode_velodyne_packet(VelodyneModel::Vlp16, fd, 0));
  }
  const std::vector<VelodyneFrame> frames = read_all(out.str(), {});
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].firings, 5u);
  EXPECT_EQ(frames[1].firings, 19u);
  EXPECT_EQ(frames[0].cloud.size(), 5u * 16u);
  EXPECT_EQ(frames[1].cloud.size(), 19u * 16u);
  EXPECT_EQ(frames[0].packets, 1u);
  EXPECT_EQ(frames[1].packets, 1u);
  EXPECT_NEAR(frames[1].start_azimuth_deg, 0.0, 1e-12);
  EXPECT_TRUE(frames[1].complete == false);  // ends with the capture
}

// Offsets and rotation corrections as the ROS driver applies them, computed
// here directly with trigonometric functions.
TEST(VelodyneDecoderCorrections, OffsetsFollowTheRosDriver) {
  VelodyneCalibration cal = default_calibration(VelodyneModel::Hdl32e);
  for (auto& l : cal.lasers) {
    l.azimuth_offset_deg = 0.1 * l.laser_id - 1.0;
    l.distance_offset = 0.01 * l.laser_id;
    l.vertical_offset = 0.02;
    l.horizontal_offset = -0.03;
  }
  const VelodyneDecoder dec(VelodyneModel::Hdl32e, cal);
  const Bytes packet = hdl_packet(17999, 3);
  PointCloud out;
  VelodynePacketInfo info;
  ASSERT_TRUE(dec.decode(packet, out, info));
  ASSERT_EQ(out.size(), 384u);
  for (std::size_t b = 0; b < 12; ++b)
    for (std::size_t l = 0; l < 32; ++l) {
      const LaserCorrection& c = cal.lasers[l];
      const double a = ((17999 + 3 * static_cast<int>(b)) / 100.0 - c.azimuth_offset_deg) * kPi / 180.0;
      const double e = c.elevation_deg * kPi / 180.0;
      const double r = 0.002 * (1000 + static_cast<double>(l)) + c.distance_offset;
      const double xy = r * std::cos(e) - c.vertical_offset * std::sin(e);
      const Eigen::Vector3d want(xy * std::cos(a) + c.horizontal_offset * std::sin(a),
                                 -(xy * std::sin(a) - c.horizontal_offset * std::cos(a)),
                                 r * std::sin(e) + c.vertical_offset * std::cos(e));
      EXPECT_LT((out.positions[32 * b + l] - want).norm(), 1e-12);
    }
  // Without corrections the same packet lies on the plain spherical formula.
  const VelodyneDecoder plain(VelodyneModel::Hdl32e);
  PointCloud p2;
  ASSERT_TRUE(plain.decode(packet, p2, info));
  EXPECT_NEAR(p2.positions[5].norm(), 0.002 * 1005, 1e-12);
  EXPECT_FALSE(plain.decode(std::span<const std::uint8_t>(packet.data(), 1205), p2, info));
  EXPECT_EQ(p2.size(), 384u);
}

}  // namespace
}  // namespace svkit
