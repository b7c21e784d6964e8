// `svkit info | convert | mesh` on Velodyne captures built from the real
// HDL-32E frames of data/ (encoded into packets with svkit's writer, position
// packets and other traffic mixed in, the last packet cut short): frames
// listed, written per frame and meshed in frame order; bad captures give
// clear messages and exit codes.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/topology.h"
#include "svkit/velodyne.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::run_svkit;

using svkit::test::q;

const PointCloud& frame(int which) {
  static const PointCloud a = read_point_cloud(test::data_path("lidar/251370668.pcd"));
  static const PointCloud b = read_point_cloud(test::data_path("lidar/251371071.pcd"));
  return which == 0 ? a : b;
}

std::size_t returns(const PointCloud& c) {
  return static_cast<std::size_t>(std::count_if(c.positions.begin(), c.positions.end(),
                                                [](const Eigen::Vector3d& p) { return p.norm() > 0.0; }));
}

// Frames A, B, A of data/ as one capture (cut them at 270 degrees to get
// them back), with position packets, DNS-like traffic on port 53 and a last
// packet cut in the middle.
void write_capture(const fs::path& path, CaptureFormat format = CaptureFormat::Pcap) {
  std::ostringstream out;
  const VelodyneCalibration cal = default_calibration(VelodyneModel::Hdl32e);
  {
    VelodyneCaptureParams p;
    p.pcap.format = format;
    p.position_every = 30;
    VelodyneCaptureWriter w(out, p);
    std::size_t n = 0;
    for (int which : {0, 1, 0})
      for (const VelodyneFiringData& f : firings_from_ordered_frame(frame(which), cal)) {
        w.add(f);
        if (++n % 1000 == 0) w.pcap().write_udp(w.time(), {{10, 0, 0, 1}, 5353}, {{10, 0, 0, 9}, 53}, std::vector<std::uint8_t>(50, 1));
      }
  }
  std::string bytes = out.str();
  std::ostringstream extra;
  {
    PcapWriterOptions o;
    o.format = format;
    PcapWriter w(extra, o);
    std::vector<VelodyneFiringData> fd(12);
    w.write_udp(2e9, {{192, 168, 1, 201}, 2368}, {{255, 255, 255, 255}, 2368},
                encode_velodyne_packet(VelodyneModel::Hdl32e, fd, 0));
  }
  const std::string rec = extra.str().substr(format == CaptureFormat::Pcap ? 24 : 60);
  bytes += rec.substr(0, rec.size() / 3);
  std::ofstream(path, std::ios::binary) << bytes;
}

class PcapCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    write_capture(*dir_ / "cap.pcap");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path capture() { return *dir_ / "cap.pcap"; }
  static test::TempDir* dir_;
};
test::TempDir* PcapCli::dir_ = nullptr;

TEST_F(PcapCli, InfoListsFramesPacketsSensorAndDuration) {
  const auto r = run_svkit("info " + q(capture()) + " --json --cut-angle 270");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "pcap");
  EXPECT_EQ(j["sensor"], "hdl32e");
  EXPECT_EQ(j["product_id"].get<int>(), 0x21);
  EXPECT_EQ(j["frames_total"].get<std::size_t>(), 3u);
  ASSERT_EQ(j["frames"].size(), 3u);
  const std::size_t want[3] = {returns(frame(0)), returns(frame(1)), returns(frame(0))};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(j["frames"][i]["index"].get<std::size_t>(), i);
    EXPECT_EQ(j["frames"][i]["points"].get<std::size_t>(), want[i]);
  }
  EXPECT_EQ(j["points"].get<std::size_t>(), want[0] + want[1] + want[2]);
  const std::size_t data = j["packets"]["data"].get<std::size_t>();
  EXPECT_EQ(data, (2159u + 2181u + 2159u + 11u) / 12u);
  EXPECT_EQ(j["packets"]["position"].get<std::size_t>(), data / 30);
  EXPECT_EQ(j["packets"]["other_udp"].get<std::size_t>(), 6u);
  EXPECT_EQ(j["packets"]["truncated_records"].get<std::size_t>(), 1u);
  // Three revolutions of 10 Hz: ~0.3 s of packets (the cut record is not read).
  EXPECT_NEAR(j["duration_s"].get<double>(), (data - 1) * 552.96e-6, 1e-5);
  // Text form.
  const auto t = run_svkit("info " + q(capture()));
  ASSERT_EQ(t.exit_code, 0) << t.err;
  for (const char* s : {"hdl32e", "frames          4", "duration", "truncated last record", "position packets"})
    EXPECT_NE(t.out.find(s), std::string::npos) << s << "\n" << t.out;
}

TEST_F(PcapCli, ConvertWritesOneFilePerFrameNamedByIndex) {
  const test::TempDir out;
  const auto r = run_svkit("convert " + q(capture()) + " -o " + q(out / "frames") + " --cut-angle 270 --report " +
                           q(out / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("truncated last record"), std::string::npos) << r.err;  // warned, not fatal
  for (int i = 0; i < 3; ++i) {
    const fs::path f = out / "frames" / ("00000" + std::to_string(i) + ".pcd");
    ASSERT_TRUE(fs::exists(f)) << f;
    const PointCloud c = read_point_cloud(f);
    const PointCloud& orig = frame(i == 1 ? 1 : 0);
    ASSERT_EQ(c.size(), returns(orig));
    ASSERT_TRUE(c.has_intensity());
    ASSERT_TRUE(c.has_ring());
    // Point k of the file is the k-th return of the frame: same range within
    // the 2 mm resolution (float32 storage included).
    std::size_t k = 0;
    double worst = 0.0;
    for (const auto& p : orig.positions)
      if (p.norm() > 0.0) worst = std::max(worst, (c.positions[k++] - p).norm());
    EXPECT_LT(worst, 0.0011);
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(out / "frames"), fs::directory_iterator{}), 3);
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(out / "r.json"));
  ASSERT_EQ(rep["frames"].size(), 3u);
  EXPECT_LT(rep["frames"][0]["timestamp"].get<double>(), rep["frames"][1]["timestamp"].get<double>());

  // --format ply, a range and a step.
  const auto p = run_svkit("convert -q " + q(capture()) + " -o " + q(out / "ply") +
                           " --cut-angle 270 --format ply --frames 1:3");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_FALSE(fs::exists(out / "ply" / "000000.ply"));
  EXPECT_TRUE(fs::exists(out / "ply" / "000001.ply"));
  EXPECT_TRUE(fs::exists(out / "ply" / "000002.ply"));
  EXPECT_EQ(read_point_cloud(out / "ply" / "000001.ply").size(), returns(frame(1)));
  const auto e = run_svkit("convert -q " + q(capture()) + " -o " + q(out / "every") + " --cut-angle 270 --every 2");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_TRUE(fs::exists(out / "every" / "000000.pcd"));
  EXPECT_FALSE(fs::exists(out / "every" / "000001.pcd"));
  EXPECT_TRUE(fs::exists(out / "every" / "000002.pcd"));
}

// The frame files and the report are committed together: a report that
// cannot be written leaves no frame file and no folder.
TEST_F(PcapCli, AFailingReportLeavesNoFrameFiles) {
  const test::TempDir out;
  const std::string bad_report = " --cut-angle 270 --report " + q(out / "nodir" / "r.json");
  test::expect_failed_run_changes_nothing(out.path(), "convert -q " + q(capture()) + " -o " + q(out / "frames") + bad_report, 2);
  fs::create_directories(out / "meshes");
  std::ofstream(out / "meshes" / "000000.ply") << "old\n";
  test::expect_failed_run_changes_nothing(out.path(), "mesh -q " + q(capture()) + " -o " + q(out / "meshes") + bad_report, 2);
}

TEST_F(PcapCli, MeshMeshesEveryFrameInOrderWithAnyThreadCount) {
  const test::TempDir out;
  const auto r = run_svkit("mesh " + q(capture()) + " -o " + q(out / "m2") + " --cut-angle 270 --threads 2 --report " +
                           q(out / "r.json") + " --supervoxels " + q(out / "sv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(out / "r.json"));
  ASSERT_EQ(rep["frames"].size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const nlohmann::json& f = rep["frames"][i];
    EXPECT_EQ(f["frame"].get<std::size_t>(), i);
    const fs::path mesh = out / "m2" / ("00000" + std::to_string(i) + ".ply");
    ASSERT_TRUE(fs::exists(mesh));
    const TriangleMesh m = read_mesh(mesh);
    EXPECT_EQ(m.num_faces(), f["faces"].get<std::size_t>());
    EXPECT_GT(m.num_faces(), 500u);
    EXPECT_TRUE(mesh_topology(m).is_clean_manifold());
    // One label line per decoded point.
    const std::string labels = test::read_file(out / "sv" / ("00000" + std::to_string(i) + ".txt"));
    EXPECT_EQ(static_cast<std::size_t>(std::count(labels.begin(), labels.end(), '\n')),
              f["points"].get<std::size_t>() + f["invalid_points"].get<std::size_t>());
  }
  EXPECT_EQ(rep["capture"]["data_packets"].get<std::size_t>(), (2159u + 2181u + 2159u + 11u) / 12u);
  EXPECT_GT(rep["frames_per_second"].get<double>(), 0.0);
  // Frames 0 and 2 are the same revolution: the same mesh, byte for byte.
  EXPECT_EQ(test::read_file(out / "m2" / "000000.ply"), test::read_file(out / "m2" / "000002.ply"));
  // One thread: the same files.
  const auto one = run_svkit("mesh -q " + q(capture()) + " -o " + q(out / "m1") + " --cut-angle 270 --threads 1");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  for (const char* name : {"000000.ply", "000001.ply", "000002.ply"})
    EXPECT_EQ(test::read_file(out / "m1" / name), test::read_file(out / "m2" / name)) << name;
  // The decoded frame meshes like the frame file itself (its points differ
  // only by float32 rounding): the same supervoxel count within 1%.
  const auto direct = run_svkit("mesh -q " + q(test::data_path("lidar/251370668.pcd")) + " -o " + q(out / "d.ply") +
                                " --report " + q(out / "d.json"));
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  const nlohmann::json d = nlohmann::json::parse(test::read_file(out / "d.json"));
  EXPECT_NEAR(rep["frames"][0]["supervoxels"].get<double>(), d["supervoxels"].get<double>(),
              0.01 * d["supervoxels"].get<double>());
}

TEST_F(PcapCli, MeshFrameSelectionAndPcapng) {
  const test::TempDir out;
  write_capture(out / "cap.pcapng", CaptureFormat::PcapNg);
  const auto r = run_svkit("mesh -q " + q(out / "cap.pcapng") + " -o " + q(out / "m") + " --frames 1:2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Cut at 0 degrees: frame 0 is the partial first turn; only frame 1 is meshed.
  EXPECT_TRUE(fs::exists(out / "m" / "000001.ply"));
  EXPECT_EQ(std::distance(fs::directory_iterator(out / "m"), fs::directory_iterator{}), 1);
  const auto c = run_svkit("mesh -q " + q(out / "cap.pcapng") + " -o " + q(out / "c") + " --complete-only");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_FALSE(fs::exists(out / "c" / "000000.ply"));  // partial
  EXPECT_TRUE(fs::exists(out / "c" / "000001.ply"));
  EXPECT_TRUE(fs::exists(out / "c" / "000002.ply"));
  EXPECT_FALSE(fs::exists(out / "c" / "000003.ply"));  // partial
}

TEST_F(PcapCli, BadCapturesGiveClearMessagesAndExitCodes) {
  const test::TempDir out;
  // Not a capture, though named like one.
  fs::copy_file(test::data_path("lidar/251370668.pcd"), out / "fake.pcap");
  for (const char* cmd : {"info", "mesh", "convert"}) {
    const std::string args = std::string(cmd) + " " + q(out / "fake.pcap") + (std::string(cmd) == "info" ? "" : " -o " + q(out / "x"));
    const auto r = run_svkit(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_NE(r.err.find("not a pcap or pcapng capture"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("looks like a PCD"), std::string::npos) << r.err;
  }
  // A capture without Velodyne traffic.
  {
    std::ofstream f(out / "dns.pcap", std::ios::binary);
    PcapWriter w(f);
    for (int i = 0; i < 4; ++i) w.write_udp(1.0 + i, {{10, 0, 0, 1}, 5353}, {{10, 0, 0, 9}, 53}, std::vector<std::uint8_t>(50, 1));
  }
  for (const char* cmd : {"mesh", "convert"}) {
    const auto r = run_svkit(std::string(cmd) + " " + q(out / "dns.pcap") + " -o " + q(out / "y"));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("no Velodyne data packets on UDP port 2368"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("53: 4 packets"), std::string::npos) << r.err;
  }
  const auto info = run_svkit("info " + q(out / "dns.pcap"));
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("no Velodyne data packets"), std::string::npos) << info.out;
  // Usage errors.
  const std::string cap = q(capture());
  for (const std::string& args : {"mesh " + cap + " -o " + q(out / "z") + " --frames 3:1",
                                  "mesh " + cap + " -o " + q(out / "z") + " --frames a:b",
                                  "mesh " + cap + " -o " + q(out / "z") + " --every 0",
                                  "mesh " + cap + " -o " + q(out / "z") + " --cut-angle 400",
                                  "mesh " + cap + " -o " + q(out / "z") + " --model hdl64",
                                  "mesh " + cap + " " + q(test::data_path("lidar/251370668.pcd")) + " -o " + q(out / "z"),
                                  "mesh " + q(test::data_path("lidar/251370668.pcd")) + " -o " + q(out / "z.ply") + " --frames 1:2",
                                  "convert " + cap + " -o " + q(out / "z") + " --format off",
                                  "convert " + cap,
                                  "info " + cap + " --cut-angle=-5"}) {
    const auto r = run_svkit(args);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << args;
  }
  // A missing calibration file is an I/O error; one of the wrong sensor a usage error.
  EXPECT_EQ(run_svkit("mesh " + cap + " -o " + q(out / "z") + " --calibration " + q(out / "none.yaml")).exit_code, 2);
  {
    std::ofstream f(out / "vlp.yaml");
    f << "lasers:\n";
    for (int i = 0; i < 16; ++i) f << "- {laser_id: " << i << ", vert_correction: 0.0}\n";
  }
  const auto wrong = run_svkit("mesh " + cap + " -o " + q(out / "z") + " --model hdl32e --calibration " + q(out / "vlp.yaml"));
  EXPECT_EQ(wrong.exit_code, 1) << wrong.err;
  EXPECT_NE(wrong.err.find("16 lasers"), std::string::npos) << wrong.err;
}

TEST(PcapCliHelp, CaptureOptionsAreListed) {
  for (const char* cmd : {"mesh", "convert", "info"}) {
    const auto r = run_svkit(std::string(cmd) + " --help");
    ASSERT_EQ(r.exit_code, 0);
    for (const char* s : {"--port", "--calibration", "--cut-angle", "2368", ".pcap"})
      EXPECT_NE(r.out.find(s), std::string::npos) << cmd << ": " << s;
  }
  const auto m = run_svkit("mesh --help");
  for (const char* s : {"--frames", "--every", "--complete-only"}) EXPECT_NE(m.out.find(s), std::string::npos) << s;
}

}  // namespace
}  // namespace svkit
