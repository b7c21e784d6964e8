// Readers and writers: the data files' exact counts, round trips that must be
// bit-exact, far-from-origin precision, organised clouds, atomic writes.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <cstdio>

#include "svkit/error.h"
#include "svkit/io.h"
#include "test_support.h"

namespace svkit {
namespace {

using test::data_path;
using test::TempDir;

// ---- the data files ---------------------------------------------------------

TEST(DataFiles, Lidar251370668Has69088PointsWithIntensity) {
  FileInfo info;
  const PointCloud c = read_point_cloud(data_path("lidar/251370668.pcd"), {}, &info);
  EXPECT_EQ(c.size(), 69088u);
  EXPECT_EQ(info.stored_points, 69088u);
  EXPECT_EQ(info.encoding, "binary");
  EXPECT_EQ(info.format, FileFormat::Pcd);
  EXPECT_EQ(info.fields, (std::vector<std::string>{"x", "y", "z", "intensity"}));
  EXPECT_TRUE(c.has_intensity());
  EXPECT_FALSE(c.has_normals());
  EXPECT_FALSE(c.is_organised());
  EXPECT_TRUE(c.file_index.empty());
  EXPECT_NO_THROW(c.validate());
  // An HDL-32E frame: the sensor is at the origin, ranges up to ~100 m.
  const BoundingBox box = bounding_box(c.positions);
  EXPECT_LT(box.max.cwiseAbs().maxCoeff(), 150.0);
  EXPECT_LT(box.min.cwiseAbs().maxCoeff(), 150.0);
}

// io.h: FileInfo::width/height are the organised size, 0 x 0 for an
// unorganised cloud; not the raw WIDTH/HEIGHT of the header (69088 x 1).
TEST(DataFiles, UnorganisedPcdReportsZeroByZeroNotTheHeaderWidth) {
  FileInfo info;
  const PointCloud c = read_point_cloud(data_path("lidar/251370668.pcd"), {}, &info);
  EXPECT_EQ(info.width, 0u);
  EXPECT_EQ(info.height, 0u);
  EXPECT_EQ(c.width, 0u);
  EXPECT_EQ(c.height, 0u);
  TempDir tmp;
  // HEIGHT 1 given explicitly, HEIGHT left out, and WIDTH 0 with HEIGHT 4
  // (no point at all): all unorganised.
  std::ofstream(tmp / "h1.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\n"
                                   "POINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
  std::ofstream(tmp / "noh.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\n"
                                    "POINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
  std::ofstream(tmp / "w0.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 4\n"
                                   "POINTS 0\nDATA binary\n";
  for (const char* name : {"h1.pcd", "noh.pcd", "w0.pcd"}) {
    SCOPED_TRACE(name);
    FileInfo i;
    const PointCloud u = read_point_cloud(tmp / name, {}, &i);
    EXPECT_EQ(i.width, 0u);
    EXPECT_EQ(i.height, 0u);
    EXPECT_EQ(u.width, 0u);
    EXPECT_EQ(u.height, 0u);
    EXPECT_FALSE(u.is_organised());
    EXPECT_EQ(i.stored_points, u.size());
  }
  // While WIDTH 2 HEIGHT 2 is organised.
  std::ofstream(tmp / "org.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\n"
                                    "POINTS 4\nDATA ascii\n1 2 3\n4 5 6\nnan nan nan\n7 8 9\n";
  FileInfo o;
  const PointCloud org = read_point_cloud(tmp / "org.pcd", {}, &o);
  EXPECT_EQ(o.width, 2u);
  EXPECT_EQ(o.height, 2u);
  EXPECT_EQ(org.size(), 3u);
  EXPECT_EQ(org.file_points(), 4u);
}

TEST(DataFiles, Lidar251371071Has69792Points) {
  const PointCloud c = read_point_cloud(data_path("lidar/251371071.pcd"));
  EXPECT_EQ(c.size(), 69792u);
  EXPECT_TRUE(c.has_intensity());
}

TEST(DataFiles, Test34Has307200StoredAnd173386FinitePoints) {
  FileInfo info;
  const PointCloud c = read_point_cloud(data_path("tabletop/test34.pcd"), {}, &info);
  EXPECT_EQ(info.encoding, "binary_compressed");
  EXPECT_EQ(info.stored_points, 307200u);
  EXPECT_EQ(c.file_points(), 307200u);
  EXPECT_EQ(c.size(), 173386u);
  EXPECT_EQ(c.width, 640u);
  EXPECT_EQ(c.height, 480u);
  EXPECT_TRUE(c.has_labels());
  EXPECT_TRUE(c.has_colors());
  EXPECT_EQ(c.file_index.size(), c.size());
  EXPECT_NO_THROW(c.validate());
  // The database's convention: label 0 marks exactly the NaN points.
  for (const std::int32_t l : c.labels) EXPECT_NE(l, 0);
}

struct DataCount {
  const char* file;
  std::size_t stored, finite;
  std::uint32_t width, height;
  bool normals, colors, labels;
};

class DataFileCounts : public ::testing::TestWithParam<DataCount> {};

TEST_P(DataFileCounts, MatchTheFile) {
  const DataCount& d = GetParam();
  FileInfo info;
  const PointCloud c = read_point_cloud(data_path(d.file), {}, &info);
  EXPECT_EQ(info.stored_points, d.stored);
  EXPECT_EQ(c.file_points(), d.stored);
  EXPECT_EQ(c.size(), d.finite);
  EXPECT_EQ(c.width, d.width);
  EXPECT_EQ(c.height, d.height);
  EXPECT_EQ(c.has_normals(), d.normals);
  EXPECT_EQ(c.has_colors(), d.colors);
  EXPECT_EQ(c.has_labels(), d.labels);
  EXPECT_NO_THROW(c.validate());
  for (const auto& p : c.positions) ASSERT_TRUE(p.allFinite());
}

INSTANTIATE_TEST_SUITE_P(
    All, DataFileCounts,
    ::testing::Values(DataCount{"lidar/251370668.pcd", 69088, 69088, 0, 0, false, false, false},
                      DataCount{"lidar/251371071.pcd", 69792, 69792, 0, 0, false, false, false},
                      DataCount{"tabletop/test16.pcd", 307200, 187775, 640, 480, false, true, true},
                      DataCount{"tabletop/test34.pcd", 307200, 173386, 640, 480, false, true, true},
                      DataCount{"tabletop/test57.pcd", 307200, 171483, 640, 480, false, true, true},
                      DataCount{"registration/chef.pcd", 5092, 5092, 0, 0, true, false, false},
                      DataCount{"registration/rs1.pcd", 289541, 289541, 0, 0, false, false, false},
                      DataCount{"registration/bun0.pcd", 397, 397, 0, 0, true, false, false}));

TEST(DataFiles, Bun0AsciiFirstPointIsExact) {
  // First data line of bun0.pcd: 0.0054215998 0.11349 0.040748999 -0.16884723 ...
  const PointCloud c = read_point_cloud(data_path("registration/bun0.pcd"));
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c.positions[0].x(), static_cast<double>(0.0054215998f));
  EXPECT_EQ(c.positions[0].y(), static_cast<double>(0.11349f));
  EXPECT_EQ(c.normals[0].x(), -0.16884723f);
}

// ---- helpers ------------------------------------------------------------------

/// A cloud with every attribute, float-exact positions, deterministic.
PointCloud make_cloud(std::size_t n, double offset = 0.0, bool all = true) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.positions.emplace_back(offset + u(rng), u(rng), u(rng));
    if (!all) continue;
    c.normals.emplace_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    c.intensity.push_back(std::abs(u(rng)) * 25.0f);
    c.ring.push_back(static_cast<std::uint16_t>(i % 32));
    c.colors.push_back(Rgb{static_cast<std::uint8_t>(i * 7), static_cast<std::uint8_t>(i * 13),
                           static_cast<std::uint8_t>(i * 29)});
    c.labels.push_back(static_cast<std::int32_t>(i % 17) - 3);
  }
  return c;
}

template <class T>
bool bits_equal(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

void expect_same_points(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_TRUE(bits_equal(a.positions[i], b.positions[i])) << i;
}

void expect_same_attributes(const PointCloud& a, const PointCloud& b) {
  expect_same_points(a, b);
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (std::size_t i = 0; i < a.normals.size(); ++i) ASSERT_TRUE(bits_equal(a.normals[i], b.normals[i])) << i;
  ASSERT_EQ(a.intensity.size(), b.intensity.size());
  for (std::size_t i = 0; i < a.intensity.size(); ++i) ASSERT_TRUE(bits_equal(a.intensity[i], b.intensity[i])) << i;
  EXPECT_EQ(a.ring, b.ring);
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.labels, b.labels);
}

// ---- PCD round trips -------------------------------------------------------------

class PcdRoundTrip : public ::testing::TestWithParam<Encoding> {};

TEST_P(PcdRoundTrip, EveryAttributeIsBitExact) {
  TempDir tmp;
  const PointCloud c = make_cloud(1000);
  WriteOptions w;
  w.encoding = GetParam();
  write_point_cloud(tmp / "c.pcd", c, w);
  FileInfo info;
  const PointCloud r = read_point_cloud(tmp / "c.pcd", {}, &info);
  expect_same_attributes(c, r);
  EXPECT_EQ(info.encoding, GetParam() == Encoding::Ascii    ? "ascii"
                           : GetParam() == Encoding::Binary ? "binary"
                                                            : "binary_compressed");
}

TEST_P(PcdRoundTrip, DoublePositionsFarFromOriginStayExact) {
  TempDir tmp;
  PointCloud c = make_cloud(200, 0.0, false);
  for (auto& p : c.positions) p += Eigen::Vector3d(512345.123456789, 5401234.987654321, 312.0004);
  WriteOptions w;
  w.encoding = GetParam();
  write_point_cloud(tmp / "utm.pcd", c, w);
  const PointCloud r = read_point_cloud(tmp / "utm.pcd");
  expect_same_points(c, r);
}

TEST_P(PcdRoundTrip, OrganisedCloudKeepsGridAndNanPlacement) {
  TempDir tmp;
  const PointCloud src = read_point_cloud(data_path("tabletop/test34.pcd"));
  WriteOptions w;
  w.encoding = GetParam();
  write_point_cloud(tmp / "org.pcd", src, w);
  FileInfo info;
  const PointCloud r = read_point_cloud(tmp / "org.pcd", {}, &info);
  EXPECT_EQ(info.width, 640u);
  EXPECT_EQ(info.height, 480u);
  EXPECT_EQ(r.width, 640u);
  EXPECT_EQ(r.height, 480u);
  EXPECT_EQ(r.file_points(), 307200u);
  EXPECT_EQ(r.file_index, src.file_index);
  expect_same_attributes(src, r);
}

INSTANTIATE_TEST_SUITE_P(Encodings, PcdRoundTrip,
                         ::testing::Values(Encoding::Binary, Encoding::Ascii, Encoding::BinaryCompressed));

TEST(PcdRoundTrip, SelectedSubsetOfOrganisedCloudWritesNanAtRemovedPoints) {
  TempDir tmp;
  const PointCloud src = read_point_cloud(data_path("tabletop/test16.pcd"));
  std::vector<std::uint32_t> keep;
  for (std::uint32_t i = 0; i < src.size(); i += 3) keep.push_back(i);
  const PointCloud sub = select(src, keep);
  write_point_cloud(tmp / "sub.pcd", sub, {.format = FileFormat::Auto, .encoding = Encoding::BinaryCompressed});
  const PointCloud r = read_point_cloud(tmp / "sub.pcd");
  EXPECT_EQ(r.width, 640u);
  EXPECT_EQ(r.file_points(), 307200u);
  EXPECT_EQ(r.file_index, sub.file_index);
  expect_same_attributes(sub, r);
}

TEST(PcdRoundTrip, CloudSelectedInReverseOrderCanBeWritten) {
  // file_index is then decreasing: not a valid() cloud, but writable; the
  // organised PCD puts every point back in its cell.
  TempDir tmp;
  const PointCloud src = read_point_cloud(data_path("tabletop/test57.pcd"));
  std::vector<std::uint32_t> rev(src.size());
  for (std::size_t i = 0; i < rev.size(); ++i) rev[i] = static_cast<std::uint32_t>(rev.size() - 1 - i);
  const PointCloud r = select(src, rev);
  write_point_cloud(tmp / "r.pcd", r);
  write_point_cloud(tmp / "r.ply", r);
  expect_same_attributes(src, read_point_cloud(tmp / "r.pcd"));
  EXPECT_EQ(read_point_cloud(tmp / "r.ply").size(), src.size());
  PointCloud dup = r;
  dup.file_index[1] = dup.file_index[0];
  EXPECT_THROW(write_point_cloud(tmp / "d.pcd", dup), InvalidArgument);
}

TEST(PcdReader, ReadsPclAsciiConventions) {
  // PCL writes packed rgb as its integer bits in ascii, COUNT > 1 fields
  // (fpfh 33) and padding fields must be parsed and skipped.
  TempDir tmp;
  std::string fpfh;
  for (int k = 0; k < 33; ++k) fpfh += " 0.5";
  std::ofstream(tmp / "a.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb fpfh _ label\nSIZE 4 4 8 4 4 1 4\n"
                                  "TYPE F F F F F U I\nCOUNT 1 1 1 1 33 1 1\nWIDTH 2\nHEIGHT 1\n"
                                  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
                               << "1 2 3.25 16711680" << fpfh << " 7 -4\n"
                               << "nan nan nan 0" << fpfh << " 0 0\n";
  FileInfo info;
  const PointCloud c = read_point_cloud(tmp / "a.pcd", {}, &info);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.file_points(), 2u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3d(1, 2, 3.25));
  EXPECT_EQ(c.colors[0], (Rgb{255, 0, 0}));
  EXPECT_EQ(c.labels[0], -4);
  EXPECT_EQ(info.fields.size(), 7u);
}

TEST(PcdViewpoint, TranslationIsTheSensorOriginAndRoundTripsExactly) {
  TempDir tmp;
  // PCL's VIEWPOINT is tx ty tz qw qx qy qz: the translation is kept as the
  // sensor origin, the rotation is not used.
  std::ofstream(tmp / "v.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                  "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0.25 -2.5 700.125 0.7071 0 0.7071 0\nPOINTS 1\n"
                                  "DATA ascii\n1 2 3\n";
  const PointCloud v = read_point_cloud(tmp / "v.pcd");
  ASSERT_TRUE(v.sensor_origin.has_value());
  EXPECT_EQ(*v.sensor_origin, Eigen::Vector3d(0.25, -2.5, 700.125));

  PointCloud c = make_cloud(50);
  c.sensor_origin = Eigen::Vector3d(1.0 / 3.0, -1e5 + 0.1, 7e-9);
  for (const Encoding e : {Encoding::Ascii, Encoding::Binary, Encoding::BinaryCompressed}) {
    write_point_cloud(tmp / "c.pcd", c, {.format = FileFormat::Auto, .encoding = e});
    const PointCloud r = read_point_cloud(tmp / "c.pcd");
    ASSERT_TRUE(r.sensor_origin.has_value());
    EXPECT_EQ(*r.sensor_origin, *c.sensor_origin);  // bit-exact: written with 17 digits
    EXPECT_EQ(select(r, std::vector<std::uint32_t>{0, 1}).sensor_origin, r.sensor_origin);
  }
  // Without one, the file says the zero viewpoint, read back as the origin.
  c.sensor_origin.reset();
  write_point_cloud(tmp / "z.pcd", c);
  EXPECT_EQ(read_point_cloud(tmp / "z.pcd").sensor_origin, std::optional<Eigen::Vector3d>(Eigen::Vector3d::Zero()));
  // Formats without a sensor pose have none.
  c.sensor_origin = Eigen::Vector3d(1, 2, 3);
  write_point_cloud(tmp / "c.ply", c);
  EXPECT_FALSE(read_point_cloud(tmp / "c.ply").sensor_origin.has_value());
  // A non-finite sensor origin is refused, in a file and in a cloud.
  std::ofstream(tmp / "n.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                  "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 nan 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n";
  EXPECT_THROW((void)read_point_cloud(tmp / "n.pcd"), FormatError);
  c.sensor_origin = Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0);
  EXPECT_THROW(c.validate(), InvalidArgument);
}

// ---- PLY ---------------------------------------------------------------------

class PlyRoundTrip : public ::testing::TestWithParam<Encoding> {};

TEST_P(PlyRoundTrip, EveryAttributeIsBitExact) {
  TempDir tmp;
  const PointCloud c = make_cloud(1000);
  write_point_cloud(tmp / "c.ply", c, {.format = FileFormat::Auto, .encoding = GetParam()});
  FileInfo info;
  const PointCloud r = read_point_cloud(tmp / "c.ply", {}, &info);
  expect_same_attributes(c, r);
  EXPECT_EQ(info.encoding, GetParam() == Encoding::Ascii ? "ascii" : "binary_little_endian");
}

TEST_P(PlyRoundTrip, FarFromOriginCloudKeepsSubMillimetreAccuracy) {
  // UTM-like coordinates from a computation (not float-exact): written as
  // double, read back exactly; float32 would be off by up to 31 mm at 5e6.
  TempDir tmp;
  PointCloud c = make_cloud(300, 0.0, false);
  for (auto& p : c.positions) p = p * 1.0000001 + Eigen::Vector3d(500000.0004, 5500000.0007, 250.0001);
  write_point_cloud(tmp / "utm.ply", c, {.format = FileFormat::Auto, .encoding = GetParam()});
  const std::string head = test::read_file(tmp / "utm.ply").substr(0, 200);
  EXPECT_NE(head.find("property double x"), std::string::npos) << head;
  const PointCloud r = read_point_cloud(tmp / "utm.ply");
  ASSERT_EQ(r.size(), c.size());
  constexpr double kMillimetre = 1e-3;
  for (std::size_t i = 0; i < c.size(); ++i) ASSERT_LT((r.positions[i] - c.positions[i]).norm(), kMillimetre);
  expect_same_points(c, r);  // in fact exact
}

TEST_P(PlyRoundTrip, FloatExactPositionsAreWrittenAsFloat) {
  TempDir tmp;
  const PointCloud c = make_cloud(10, 0.0, false);
  write_point_cloud(tmp / "f.ply", c, {.format = FileFormat::Auto, .encoding = GetParam()});
  EXPECT_NE(test::read_file(tmp / "f.ply").find("property float x"), std::string::npos);
}

// Computed positions near the origin (not float-exact) go to float32, which
// moves none by more than kFloatPositionTolerance; --precision forces either.
TEST_P(PlyRoundTrip, PositionsWithinTheToleranceOfFloatAreWrittenAsFloat) {
  TempDir tmp;
  PointCloud c = make_cloud(300, 0.0, false);
  for (auto& p : c.positions) p = p * 1.0000001 + Eigen::Vector3d(100.00003, -200.00007, 0.1);
  ASSERT_FALSE(positions_as_float(c.positions, Precision::Double));
  write_point_cloud(tmp / "a.ply", c, {.format = FileFormat::Auto, .encoding = GetParam()});
  EXPECT_NE(test::read_file(tmp / "a.ply").find("property float x"), std::string::npos);
  const PointCloud r = read_point_cloud(tmp / "a.ply");
  ASSERT_EQ(r.size(), c.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) worst = std::max(worst, (r.positions[i] - c.positions[i]).cwiseAbs().maxCoeff());
  EXPECT_GT(worst, 0.0);  // rounded, not exact
  EXPECT_LE(worst, kFloatPositionTolerance);
  write_point_cloud(tmp / "d.ply", c, {.format = FileFormat::Auto, .encoding = GetParam(), .precision = Precision::Double});
  EXPECT_NE(test::read_file(tmp / "d.ply").find("property double x"), std::string::npos);
  expect_same_points(c, read_point_cloud(tmp / "d.ply"));
}

TEST(Precision, AutoKeepsFloatUpToTheToleranceAndForcedChoicesWin) {
  // float32 spacing is 2^-12 = 2.4e-4 between 2048 and 4096: 3000 + 1.2e-4
  // rounds by about 1.2e-4 > 1e-4, 3000 + 5e-5 by 5e-5.
  const std::vector<Eigen::Vector3d> far = {{3000.00012, 0, 0}}, near = {{3000.00005, 0, 0}};
  EXPECT_FALSE(positions_as_float(far, Precision::Auto));
  EXPECT_TRUE(positions_as_float(near, Precision::Auto));
  EXPECT_TRUE(positions_as_float(far, Precision::Float));
  EXPECT_FALSE(positions_as_float(near, Precision::Double));
  const std::vector<Eigen::Vector3d> invalid = {{std::nan(""), 0, 0}}, huge = {{1e39, 0, 0}};
  EXPECT_TRUE(positions_as_float(invalid, Precision::Auto));
  EXPECT_FALSE(positions_as_float(huge, Precision::Auto));
  EXPECT_EQ(parse_precision("float"), Precision::Float);
  EXPECT_THROW((void)parse_precision("half"), InvalidArgument);
}

TEST(Precision, PcdFollowsTheSameRule) {
  TempDir tmp;
  PointCloud c;
  c.positions = {{3000.00012, 1, 2}, {0, 0, 0}};
  write_point_cloud(tmp / "far.pcd", c);
  EXPECT_NE(test::read_file(tmp / "far.pcd").find("SIZE 8 8 8"), std::string::npos);
  write_point_cloud(tmp / "float.pcd", c, {.precision = Precision::Float});
  EXPECT_NE(test::read_file(tmp / "float.pcd").find("SIZE 4 4 4"), std::string::npos);
  c.positions[0].x() = 3000.00005;
  write_point_cloud(tmp / "near.pcd", c, {.encoding = Encoding::Ascii});
  EXPECT_NE(test::read_file(tmp / "near.pcd").find("SIZE 4 4 4"), std::string::npos);
}

TEST_P(PlyRoundTrip, MeshWithExtraVertexPropertiesKeepsThem) {
  TempDir tmp;
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  m.vertex_normals.assign(4, Eigen::Vector3f(0, 0, 1));
  m.vertex_colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {7, 8, 9}};
  m.vertex_properties.push_back({"supervoxel_id", VertexProperty::Type::Int32, {5, 5, 123456789, -2}});
  m.vertex_properties.push_back({"width", VertexProperty::Type::Float32, {0.25, 0.5, 0.125, 3.0}});
  write_mesh(tmp / "m.ply", m, {.format = FileFormat::Auto, .encoding = GetParam()});
  const std::string text = test::read_file(tmp / "m.ply");
  EXPECT_NE(text.find("property int supervoxel_id\n"), std::string::npos);
  EXPECT_NE(text.find("property float width\n"), std::string::npos);
  EXPECT_NE(text.find("element face 2\n"), std::string::npos);
  FileInfo info;
  const TriangleMesh r = read_mesh(tmp / "m.ply", {}, &info);
  EXPECT_EQ(info.faces, 2u);
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_EQ(r.vertex_normals, m.vertex_normals);
  EXPECT_EQ(r.vertex_colors, m.vertex_colors);
  ASSERT_EQ(r.vertex_properties.size(), 2u);
  EXPECT_EQ(r.vertex_properties[0].name, "supervoxel_id");
  EXPECT_EQ(r.vertex_properties[0].type, VertexProperty::Type::Int32);
  EXPECT_EQ(r.vertex_properties[0].values, m.vertex_properties[0].values);
  EXPECT_EQ(r.vertex_properties[1].name, "width");
  EXPECT_EQ(r.vertex_properties[1].type, VertexProperty::Type::Float32);
  EXPECT_EQ(r.vertex_properties[1].values, m.vertex_properties[1].values);
  // The same file read as a point cloud: its vertices.
  const PointCloud c = read_point_cloud(tmp / "m.ply");
  EXPECT_EQ(c.positions, m.vertices);
  EXPECT_EQ(c.colors, m.vertex_colors);
}

INSTANTIATE_TEST_SUITE_P(Encodings, PlyRoundTrip, ::testing::Values(Encoding::Binary, Encoding::Ascii));

TEST(PlyRoundTrip, NonManifoldMeshKeepsEveryFace) {
  // Three triangles on one edge: a halfedge mesh would drop one.
  TempDir tmp;
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  for (const char* name : {"m.ply", "m.off", "m.obj"}) {
    write_mesh(tmp / name, m);
    const TriangleMesh r = read_mesh(tmp / name);
    EXPECT_EQ(r.faces, m.faces) << name;
  }
}

/// Big-endian PLY with mixed types, float colours, a comment, obj_info and an
/// unknown element with a list, written byte by byte.
std::string big_endian_ply() {
  std::string s =
      "ply\nformat binary_big_endian 1.0\ncomment made by hand\nobj_info test\n"
      "element vertex 2\nproperty double x\nproperty float y\nproperty int16 z\nproperty uchar intensity\n"
      "property float red\nproperty float green\nproperty float blue\nproperty uint label\n"
      "element edge 2\nproperty list ushort int vertex1\nproperty char flag\n"
      "element face 1\nproperty list uchar uint vertex_indices\nend_header\n";
  auto be = [&s](auto v) {
    unsigned char b[sizeof v];
    std::memcpy(b, &v, sizeof v);
    for (std::size_t i = sizeof v; i-- > 0;) s.push_back(static_cast<char>(b[i]));
  };
  be(1.5);
  be(-2.25f);
  be(std::int16_t{-300});
  be(std::uint8_t{200});
  be(1.0f);
  be(0.0f);
  be(0.5f);
  be(std::uint32_t{70000});
  be(-1e6);
  be(3.0f);
  be(std::int16_t{7});
  be(std::uint8_t{1});
  be(0.0f);
  be(1.0f);
  be(0.0f);
  be(std::uint32_t{3});
  // edges: a list of 2 and a list of 0
  be(std::uint16_t{2});
  be(std::int32_t{0});
  be(std::int32_t{1});
  be(std::int8_t{-1});
  be(std::uint16_t{0});
  be(std::int8_t{5});
  // one quad face... with 2 vertices only there are none; use a triangle 0 1 0
  be(std::uint8_t{3});
  be(std::uint32_t{0});
  be(std::uint32_t{1});
  be(std::uint32_t{0});
  return s;
}

TEST(PlyReader, ReadsBigEndianMixedTypesAndSkipsUnknownElements) {
  TempDir tmp;
  { std::ofstream(tmp / "be.ply", std::ios::binary) << big_endian_ply(); }
  FileInfo info;
  const PointCloud c = read_point_cloud(tmp / "be.ply", {}, &info);
  EXPECT_EQ(info.encoding, "binary_big_endian");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[0], Eigen::Vector3d(1.5, -2.25, -300));
  EXPECT_EQ(c.positions[1], Eigen::Vector3d(-1e6, 3.0, 7));
  EXPECT_EQ(c.intensity, (std::vector<float>{200.0f, 1.0f}));
  EXPECT_EQ(c.colors[0], (Rgb{255, 0, 128}));
  EXPECT_EQ(c.colors[1], (Rgb{0, 255, 0}));
  EXPECT_EQ(c.labels, (std::vector<std::int32_t>{70000, 3}));
  const TriangleMesh m = read_mesh(tmp / "be.ply");
  EXPECT_EQ(m.faces.size(), 1u);
}

TEST(PlyReader, AsciiWithPolygonsIsFanTriangulated) {
  TempDir tmp;
  std::ofstream(tmp / "q.ply") << "ply\nformat ascii 1.0\nelement vertex 5\nproperty float32 x\nproperty float32 y\n"
                                  "property float32 z\nproperty int8 quality\nelement face 1\n"
                                  "property list uint8 int32 vertex_index\nend_header\n"
                                  "0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n0.5 1.5 0 5\n5 0 1 2 3 4\n";
  const TriangleMesh m = read_mesh(tmp / "q.ply");
  EXPECT_EQ(m.faces, (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
  ASSERT_EQ(m.vertex_properties.size(), 1u);
  EXPECT_EQ(m.vertex_properties[0].name, "quality");
  EXPECT_EQ(m.vertex_properties[0].values[4], 5.0);
}

TEST(PlyReader, ConvertedDataFileKeepsItsPoints) {
  TempDir tmp;
  const PointCloud src = read_point_cloud(data_path("lidar/251370668.pcd"));
  write_point_cloud(tmp / "l.ply", src);
  const PointCloud r = read_point_cloud(tmp / "l.ply");
  expect_same_attributes(src, r);
}

// ---- OFF / OBJ --------------------------------------------------------------------

class TextMeshRoundTrip : public ::testing::TestWithParam<const char*> {};

TEST_P(TextMeshRoundTrip, VerticesFacesNormalsColoursAreExact) {
  TempDir tmp;
  TriangleMesh m;
  m.vertices = {{512345.123456789, 5412345.987654321, 12.3456}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.1}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  m.vertex_normals = {{0, 0, 1}, {0.6f, 0, 0.8f}, {0, 0.1f, 0.99498743f}, {1, 0, 0}};
  m.vertex_colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {1, 2, 3}};
  const auto path = tmp / (std::string("m.") + GetParam());
  write_mesh(path, m);
  FileInfo info;
  const TriangleMesh r = read_mesh(path, {}, &info);
  EXPECT_EQ(info.faces, 2u);
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
  // OFF is written without normals (plain OFF / COFF), OBJ keeps them.
  if (std::string(GetParam()) == "off")
    EXPECT_TRUE(r.vertex_normals.empty());
  else
    EXPECT_EQ(r.vertex_normals, m.vertex_normals);
  EXPECT_EQ(r.vertex_colors, m.vertex_colors);
  const PointCloud c = read_point_cloud(path);
  EXPECT_EQ(c.positions, m.vertices);
}

// meshio reads only a first line `OFF`: the header is plain OFF unless the
// mesh has colours (COFF), whatever its normals.
TEST(OffWriter, PlainOffUnlessColoured) {
  TempDir tmp;
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}};
  m.vertex_normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  write_mesh(tmp / "n.off", m);
  EXPECT_EQ(test::read_file(tmp / "n.off"), "OFF\n3 1 0\n 0 0 0\n 1 0 0\n 0 1 0\n3 0 1 2\n");
  m.vertex_colors = {{186, 0, 0}, {0, 255, 0}, {0, 0, 1}};
  write_mesh(tmp / "c.off", m);
  EXPECT_EQ(test::read_file(tmp / "c.off"), "COFF\n3 1 0\n 0 0 0 186 0 0\n 1 0 0 0 255 0\n 0 1 0 0 0 1\n3 0 1 2\n");
}

INSTANTIATE_TEST_SUITE_P(Formats, TextMeshRoundTrip, ::testing::Values("off", "obj"));

TEST(ObjReader, NegativeIndicesSlashFormsAndPolygons) {
  TempDir tmp;
  std::ofstream(tmp / "a.obj") << "# a quad\nmtllib x.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\n"
                                  "vn 0 0 1\ns off\nf -4/1/1 -3/1/1 -2/1/1 -1/1/1\n";
  const TriangleMesh m = read_mesh(tmp / "a.obj");
  EXPECT_EQ(m.faces, (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}}));
  ASSERT_EQ(m.vertex_normals.size(), 4u);
  EXPECT_EQ(m.vertex_normals[3], Eigen::Vector3f(0, 0, 1));
}

TEST(OffReader, CountsOnTheHeaderLineAndComments) {
  TempDir tmp;
  std::ofstream(tmp / "a.off") << "OFF 4 1 0\n# comment\n0 0 0\n1 0 0\n1 1 0 # trailing\n0 1 0\n4 0 1 2 3 255 0 0\n";
  const TriangleMesh m = read_mesh(tmp / "a.off");
  EXPECT_EQ(m.num_vertices(), 4u);
  EXPECT_EQ(m.num_faces(), 2u);
}

// ---- XYZ ----------------------------------------------------------------------

TEST(XyzRoundTrip, EveryAttributeIsBitExact) {
  TempDir tmp;
  PointCloud c = make_cloud(500);
  c.positions[3] += Eigen::Vector3d(512345.123456789, 0, 0);
  write_point_cloud(tmp / "c.xyz", c);
  const PointCloud r = read_point_cloud(tmp / "c.xyz");
  expect_same_attributes(c, r);
}

TEST(XyzReader, ColumnRule) {
  TempDir tmp;
  std::ofstream(tmp / "3.txt") << "# plain\n1 2 3\n4 5 6\n";
  std::ofstream(tmp / "4.xyz") << "1 2 3 0.5\n";
  std::ofstream(tmp / "6c.xyz") << "1,2,3,255,0,10\n4,5,6,0,1,2\n";
  std::ofstream(tmp / "6n.xyz") << "1 2 3 0 0 1\n4 5 6 0.6 0 0.8\n";
  std::ofstream(tmp / "7.pts") << "1 2 3 -5 10 20 30\n";
  std::ofstream(tmp / "9.xyz") << "1 2 3 0.6 0 0.8 10 20 30\n";
  std::ofstream(tmp / "cc.txt") << "//X,Y,Z,R,G,B,Nx,Ny,Nz\n1,2,3,10,20,30,0,0,1\n";
  EXPECT_EQ(read_point_cloud(tmp / "3.txt").size(), 2u);
  EXPECT_EQ(read_point_cloud(tmp / "4.xyz").intensity, std::vector<float>{0.5f});
  const PointCloud c6 = read_point_cloud(tmp / "6c.xyz");
  EXPECT_EQ(c6.colors, (std::vector<Rgb>{{255, 0, 10}, {0, 1, 2}}));
  EXPECT_FALSE(c6.has_normals());
  const PointCloud n6 = read_point_cloud(tmp / "6n.xyz");
  EXPECT_TRUE(n6.has_normals());
  EXPECT_FALSE(n6.has_colors());
  const PointCloud c7 = read_point_cloud(tmp / "7.pts");
  EXPECT_EQ(c7.intensity, std::vector<float>{-5.0f});
  EXPECT_EQ(c7.colors, std::vector<Rgb>{(Rgb{10, 20, 30})});
  const PointCloud c9 = read_point_cloud(tmp / "9.xyz");
  EXPECT_EQ(c9.normals[0], Eigen::Vector3f(0.6f, 0, 0.8f));
  EXPECT_EQ(c9.colors, std::vector<Rgb>{(Rgb{10, 20, 30})});
  const PointCloud cc = read_point_cloud(tmp / "cc.txt");
  EXPECT_EQ(cc.colors, std::vector<Rgb>{(Rgb{10, 20, 30})});
  EXPECT_EQ(cc.normals[0], Eigen::Vector3f(0, 0, 1));
}

// ---- KITTI / nuScenes -----------------------------------------------------------------

TEST(BinRoundTrip, KittiAndNuscenes) {
  TempDir tmp;
  PointCloud c = make_cloud(100, 0.0, false);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.intensity.push_back(static_cast<float>(i) * 0.5f);
    c.ring.push_back(static_cast<std::uint16_t>(i % 32));
  }
  write_point_cloud(tmp / "k.bin", c);
  EXPECT_EQ(std::filesystem::file_size(tmp / "k.bin"), 100u * 16);
  const PointCloud k = read_point_cloud(tmp / "k.bin");
  expect_same_points(c, k);
  EXPECT_EQ(k.intensity, c.intensity);
  EXPECT_FALSE(k.has_ring());
  write_point_cloud(tmp / "n.pcd.bin", c);
  EXPECT_EQ(std::filesystem::file_size(tmp / "n.pcd.bin"), 100u * 20);
  FileInfo info;
  const PointCloud n = read_point_cloud(tmp / "n.pcd.bin", {}, &info);
  EXPECT_EQ(info.format, FileFormat::NuscenesBin);
  expect_same_points(c, n);
  EXPECT_EQ(n.intensity, c.intensity);
  EXPECT_EQ(n.ring, c.ring);
}

// ---- speed ----------------------------------------------------------------------

// ---- every writer, any scale -----------------------------------------------------

TEST(AllFormats, RoundTripIsExactAtScales1e8AndMinus8) {
  // Rescaled (not float-exact) positions: every format that stores doubles
  // must give them back bit-exact with Precision::Double, and within
  // kFloatPositionTolerance with Precision::Auto (exact at 1e8, where Auto
  // must choose double); the float-only KITTI format to float32.
  TempDir tmp;
  for (const double scale : {1e8, 1e-8, 1.0}) {
    PointCloud c = make_cloud(50, 0.0, false);
    for (auto& p : c.positions) p *= scale * 1.0000001;
    for (const char* name : {"a.pcd", "a.ply", "a.xyz", "a.off", "a.obj"}) {
      for (const Encoding e : {Encoding::Binary, Encoding::Ascii, Encoding::BinaryCompressed}) {
        write_point_cloud(tmp / name, c, {.format = FileFormat::Auto, .encoding = e, .precision = Precision::Double});
        expect_same_points(c, read_point_cloud(tmp / name));
        write_point_cloud(tmp / name, c, {.format = FileFormat::Auto, .encoding = e});
        const PointCloud r = read_point_cloud(tmp / name);
        ASSERT_EQ(r.size(), c.size());
        if (scale == 1e8) expect_same_points(c, r);
        for (std::size_t i = 0; i < c.size(); ++i)
          ASSERT_LE((r.positions[i] - c.positions[i]).cwiseAbs().maxCoeff(), kFloatPositionTolerance) << name;
      }
    }
    write_point_cloud(tmp / "a.bin", c);
    const PointCloud k = read_point_cloud(tmp / "a.bin");
    ASSERT_EQ(k.size(), c.size());
    for (std::size_t i = 0; i < c.size(); ++i)
      EXPECT_EQ(k.positions[i], c.positions[i].cast<float>().cast<double>());
  }
}

TEST(ToFileOrder, SpreadsValuesToFilePositions) {
  const PointCloud c = read_point_cloud(data_path("tabletop/test34.pcd"));
  const std::vector<std::int32_t> out = to_file_order<std::int32_t>(c, c.labels, 0);
  ASSERT_EQ(out.size(), 307200u);
  std::size_t nonzero = 0;
  for (const std::int32_t l : out) nonzero += l != 0;
  EXPECT_EQ(nonzero, c.size());  // label 0 marks the NaN points of the file
}

// ---- atomic writes --------------------------------------------------------------

TEST(WriteAtomically, ExistingFileSurvivesAThrowingBody) {
  TempDir tmp;
  const auto path = tmp / "keep.txt";
  std::ofstream(path) << "good";
  EXPECT_THROW(write_atomically(path,
                                [](std::ostream& out) {
                                  out << "half-written";
                                  throw IoError("boom");
                                }),
               IoError);
  EXPECT_EQ(test::read_file(path), "good");
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp.path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u) << "the temporary file must be removed";
}

TEST(WriteAtomically, ReplacesTheFileOnSuccess) {
  TempDir tmp;
  const auto path = tmp / "f.txt";
  std::ofstream(path) << "old";
  write_atomically(path, [](std::ostream& out) { out << "new"; });
  EXPECT_EQ(test::read_file(path), "new");
}

TEST(WriteAtomically, UnwritableFolderIsIoError) {
  EXPECT_THROW(write_atomically("/nonexistent_svkit_dir/x.pcd", [](std::ostream&) {}), IoError);
}

// ---- labels ---------------------------------------------------------------------

TEST(Labels, RoundTrip) {
  TempDir tmp;
  const std::vector<std::int32_t> l{0, -1, 7, 2147483647, -2147483647 - 1};
  write_labels(tmp / "l.txt", l);
  EXPECT_EQ(read_labels(tmp / "l.txt"), l);
}

TEST(Labels, NonIntegerLineIsFormatErrorWithLineNumber) {
  TempDir tmp;
  // One label per line, or lines of several (svkit mesh --supervoxels: "id sharp").
  for (const auto& [text, line] : {std::pair{"1\n2\nthree\n", "line 3"}, std::pair{"1 2\n3 x\n", "line 2"}}) {
    std::ofstream(tmp / "l.txt") << text;
    try {
      (void)read_labels(tmp / "l.txt");
      ADD_FAILURE() << text;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(line), std::string::npos) << e.what();
    }
  }
}

TEST(Labels, ColumnOfSvkitMeshSupervoxelFile) {
  // svkit mesh --supervoxels writes "supervoxel_id sharp" per point.
  TempDir tmp;
  std::ofstream(tmp / "sv.txt") << "615 0\n-1 0\n1017 1\n";
  EXPECT_EQ(read_labels(tmp / "sv.txt"), (std::vector<std::int32_t>{615, -1, 1017}));
  EXPECT_EQ(read_labels(tmp / "sv.txt", 1), (std::vector<std::int32_t>{0, 0, 1}));
  EXPECT_THROW((void)read_labels(tmp / "sv.txt", 2), FormatError);
}

// ---- formats by name -------------------------------------------------------------

TEST(FileFormats, FromPathAndName) {
  EXPECT_EQ(format_from_path("a/b.PCD"), FileFormat::Pcd);
  EXPECT_EQ(format_from_path("x.pcd.bin"), FileFormat::NuscenesBin);
  EXPECT_EQ(format_from_path("x.bin"), FileFormat::KittiBin);
  EXPECT_EQ(format_from_path("x.ply"), FileFormat::Ply);
  EXPECT_EQ(format_from_path("x.txt"), FileFormat::Xyz);
  EXPECT_EQ(format_from_path("x.off"), FileFormat::Off);
  EXPECT_EQ(format_from_path("x.obj"), FileFormat::Obj);
  EXPECT_THROW((void)format_from_path("x.las"), InvalidArgument);
  EXPECT_EQ(parse_file_format("nuscenes"), FileFormat::NuscenesBin);
  EXPECT_EQ(parse_file_format("bin"), FileFormat::KittiBin);
  EXPECT_THROW((void)parse_file_format("las"), InvalidArgument);
  for (FileFormat f : {FileFormat::Auto, FileFormat::Ply, FileFormat::Pcd, FileFormat::Xyz, FileFormat::KittiBin,
                       FileFormat::NuscenesBin, FileFormat::Off, FileFormat::Obj})
    EXPECT_EQ(parse_file_format(to_string(f)), f);
}

// ---- PointCloud -----------------------------------------------------------------

TEST(PointCloudValidate, CatchesBadLengthsAndIndices) {
  PointCloud c = make_cloud(10);
  EXPECT_NO_THROW(c.validate());
  c.intensity.pop_back();
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = make_cloud(10);
  c.file_index = {0, 1, 2, 3, 4, 5, 6, 7, 9, 8};
  c.file_point_count = 10;
  EXPECT_THROW(c.validate(), InvalidArgument);
  c.file_index = {0, 1, 2, 3, 4, 5, 6, 7, 8, 10};
  EXPECT_THROW(c.validate(), InvalidArgument);
  c = make_cloud(10);
  c.positions[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(c.validate(), InvalidArgument);
}

TEST(PointCloudSelect, KeepsAttributesAndFileMapping) {
  PointCloud c = make_cloud(10);
  c.file_index = {0, 2, 3, 5, 6, 8, 9, 11, 12, 14};
  c.file_point_count = 15;
  c.width = 5;
  c.height = 3;
  const std::vector<std::uint32_t> idx{1, 4, 9};
  const PointCloud s = select(c, idx);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.positions[1], c.positions[4]);
  EXPECT_EQ(s.labels[2], c.labels[9]);
  EXPECT_EQ(s.file_index, (std::vector<std::uint32_t>{2, 6, 14}));
  EXPECT_EQ(s.file_points(), 15u);
  EXPECT_EQ(s.width, 5u);
  EXPECT_NO_THROW(s.validate());
  const std::vector<std::uint32_t> bad{10};
  EXPECT_THROW((void)select(c, bad), InvalidArgument);
}

TEST(BoundingBoxTest, EmptyAndNonEmpty) {
  EXPECT_TRUE(bounding_box({}).empty);
  const std::vector<Eigen::Vector3d> p{{1, 5, -2}, {-1, 2, 3}};
  const BoundingBox b = bounding_box(p);
  EXPECT_FALSE(b.empty);
  EXPECT_EQ(b.min, Eigen::Vector3d(-1, 2, -2));
  EXPECT_EQ(b.max, Eigen::Vector3d(1, 5, 3));
}

}  // namespace
}  // namespace svkit
