// Malformed files: every reader throws svkit::FormatError (or IoError /
// InvalidArgument) naming the file and the problem; never a crash, a hang, a
// huge allocation or silently wrong points.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include "svkit/error.h"
#include "svkit/io.h"
#include "test_support.h"

namespace svkit {
namespace {

using test::TempDir;

void write_bytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

/// Reads `p` and expects a FormatError whose message contains the file name
/// and every one of `words`.
void expect_format_error(const std::filesystem::path& p, std::initializer_list<const char*> words = {},
                         bool mesh = false) {
  try {
    if (mesh)
      (void)read_mesh(p);
    else
      (void)read_point_cloud(p);
    ADD_FAILURE() << "no error for " << p;
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(p.filename().string()), std::string::npos) << msg;
    for (const char* w : words) EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' not in: " << msg;
  }
}

std::string pcd_header(const std::string& fields, const std::string& size, const std::string& type,
                       const std::string& count, std::size_t points, const std::string& data) {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count +
         "\nWIDTH " + std::to_string(points) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(points) + "\nDATA " + data + "\n";
}

std::string floats(std::initializer_list<float> v) {
  std::string s(v.size() * 4, '\0');
  std::memcpy(s.data(), std::data(v), s.size());
  return s;
}

TEST(BadInput, EmptyFileIsFormatErrorInEveryFormat) {
  TempDir tmp;
  for (const char* name : {"e.pcd", "e.ply", "e.xyz", "e.bin", "e.pcd.bin", "e.off", "e.obj"}) {
    write_bytes(tmp / name, "");
    expect_format_error(tmp / name, {"empty"});
  }
  write_bytes(tmp / "e.ply", "");
  expect_format_error(tmp / "e.ply", {"empty"}, true);
}

TEST(BadInput, TruncatedBinaryPcd) {
  TempDir tmp;
  const std::string h = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 3, "binary");
  write_bytes(tmp / "t.pcd", h + floats({1, 2, 3, 4, 5, 6, 7, 8}));  // 8 of 9 floats
  expect_format_error(tmp / "t.pcd", {"3 points", "32 data bytes"});
}

TEST(BadInput, TruncatedBinaryPly) {
  TempDir tmp;
  const std::string h =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  write_bytes(tmp / "v.ply", h + floats({1, 2, 3, 4, 5, 6, 7}));
  expect_format_error(tmp / "v.ply", {"vertex", "3 records"});
  std::string face = "\x03";
  face += std::string(6, '\0');  // 3 indices need 12 bytes
  write_bytes(tmp / "f.ply", h + floats({1, 2, 3, 4, 5, 6, 7, 8, 9}) + face);
  expect_format_error(tmp / "f.ply", {"truncated", "byte"});
}

TEST(BadInput, TruncatedKittiBin) {
  TempDir tmp;
  write_bytes(tmp / "k.bin", floats({1, 2, 3, 4, 5, 6}));
  expect_format_error(tmp / "k.bin", {"not a multiple of 16"});
  write_bytes(tmp / "n.pcd.bin", floats({1, 2, 3, 4, 5, 6, 7, 8}));
  expect_format_error(tmp / "n.pcd.bin", {"not a multiple of 20"});
}

TEST(BadInput, HeaderAnnouncingHugeCountsDoesNotAllocate) {
  // 1e12 points in a ~200-byte file: rejected before any allocation (an
  // attempt would throw std::bad_alloc or take minutes).
  TempDir tmp;
  write_bytes(tmp / "a.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 4000000000u, "binary") + floats({1, 2, 3}));
  expect_format_error(tmp / "a.pcd", {"4000000000 points"});
  std::string big = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "binary");
  big.replace(big.find("WIDTH 1"), 7, "WIDTH 1000000000000");
  big.replace(big.find("POINTS 1"), 8, "POINTS 1000000000000");
  write_bytes(tmp / "b.pcd", big + floats({1, 2, 3}));
  expect_format_error(tmp / "b.pcd");
  write_bytes(tmp / "c.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 3000000000u, "ascii") + "1 2 3\n");
  expect_format_error(tmp / "c.pcd", {"3000000000 points"});
  write_bytes(tmp / "d.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1000000, "binary_compressed") +
                                 std::string("\x10\0\0\0\0\x24\xf4\0", 8) + std::string(16, 'a'));
  expect_format_error(tmp / "d.pcd", {"compressed"});
  write_bytes(tmp / "e.ply",
              "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
              "property float y\nproperty float z\nend_header\n" + floats({1, 2, 3}));
  expect_format_error(tmp / "e.ply", {"1000000000000 records"});
  write_bytes(tmp / "f.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "element face 1000000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  expect_format_error(tmp / "f.ply", {"face", "1000000000000"});
  write_bytes(tmp / "g.off", "OFF\n1000000000 1 0\n0 0 0\n");
  expect_format_error(tmp / "g.off", {"1000000000 vertices"}, true);
}

TEST(BadInput, HeaderAnnouncesMorePointsThanTheDataHolds) {
  TempDir tmp;
  write_bytes(tmp / "a.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 3, "ascii") + "1.000 2.000 3.000\n4 5 6\n");
  expect_format_error(tmp / "a.pcd", {"3 points", "ends after 2"});
  write_bytes(tmp / "b.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "end_header\n0 0 0\n1 0 0\n");
  expect_format_error(tmp / "b.ply", {"ends before"});
  write_bytes(tmp / "c.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n");
  expect_format_error(tmp / "c.off", {"faces"}, true);
}

TEST(BadInput, UnknownPcdTypeOrSize) {
  TempDir tmp;
  write_bytes(tmp / "a.pcd", pcd_header("x y z", "2 4 4", "F F F", "1 1 1", 1, "binary") + std::string(10, '\0'));
  expect_format_error(tmp / "a.pcd", {"'x'", "TYPE 'F'", "SIZE 2"});
  write_bytes(tmp / "b.pcd", pcd_header("x y z", "4 4 4", "F Q F", "1 1 1", 1, "binary") + std::string(12, '\0'));
  expect_format_error(tmp / "b.pcd", {"'y'", "TYPE 'Q'"});
  write_bytes(tmp / "c.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "binary_lz4") + std::string(12, '\0'));
  expect_format_error(tmp / "c.pcd", {"DATA"});
  write_bytes(tmp / "d.pcd", pcd_header("x y", "4 4", "F F", "1 1", 1, "binary") + std::string(8, '\0'));
  expect_format_error(tmp / "d.pcd", {"x, y and z"});
}

TEST(BadInput, LzfBlockThatFailsToDecompress) {
  TempDir tmp;
  // Sizes consistent with the header, content garbage: a back reference
  // before the start of the output.
  const std::string h = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 2, "binary_compressed");
  std::string block("\xe0\xff\xff\xe0\xff\xff\xe0\xff\xff\xe0\xff\xff", 12);
  std::string sizes(8, '\0');
  const std::uint32_t packed = 12, unpacked = 24;
  std::memcpy(sizes.data(), &packed, 4);
  std::memcpy(sizes.data() + 4, &unpacked, 4);
  write_bytes(tmp / "z.pcd", h + sizes + block);
  expect_format_error(tmp / "z.pcd", {"LZF", "decompress"});
  // Uncompressed size that disagrees with POINTS x point size.
  const std::uint32_t wrong = 20;
  std::memcpy(sizes.data() + 4, &wrong, 4);
  write_bytes(tmp / "y.pcd", h + sizes + block);
  expect_format_error(tmp / "y.pcd", {"uncompressed size 20"});
}

TEST(BadInput, FaceIndexOutOfRangeNamesTheFace) {
  TempDir tmp;
  const std::string h =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  write_bytes(tmp / "a.ply", h + "3 0 1 2\n3 0 1 3\n");
  expect_format_error(tmp / "a.ply", {"face 1", "vertex 3", "3 vertices"}, true);
  write_bytes(tmp / "b.ply", h + "3 0 1 2\n3 0 -1 2\n");
  expect_format_error(tmp / "b.ply", {"face 1", "vertex -1"}, true);
  // The binary encoding of the same.
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n" +
      floats({0, 0, 0, 1, 0, 0, 0, 1, 0}) + "\x03";
  const std::uint32_t idx[3] = {0, 1, 99};
  bin.append(reinterpret_cast<const char*>(idx), 12);
  write_bytes(tmp / "c.ply", bin);
  expect_format_error(tmp / "c.ply", {"face 0", "vertex 99"}, true);
  write_bytes(tmp / "d.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  expect_format_error(tmp / "d.off", {"face 0", "vertex 3", "line 6"}, true);
  write_bytes(tmp / "e.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  expect_format_error(tmp / "e.obj", {"face 0", "vertex 4", "line 4"}, true);
  // A TriangleMesh with a bad index is refused by the writer.
  TriangleMesh m;
  m.vertices = {{0, 0, 0}};
  m.faces = {{0, 0, 1}};
  EXPECT_THROW(write_mesh(tmp / "w.ply", m), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(tmp / "w.ply"));
}

TEST(BadInput, NanAndInfCoordinatesAreSkippedAndCounted) {
  TempDir tmp;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  write_bytes(tmp / "a.pcd", pcd_header("x y z intensity", "4 4 4 4", "F F F F", "1 1 1 1", 4, "binary") +
                                 floats({1, 2, 3, 10, nan, 0, 0, 11, 4, -inf, 6, 12, 7, 8, 9, 13}));
  const PointCloud c = read_point_cloud(tmp / "a.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.file_points(), 4u);
  EXPECT_EQ(c.file_index, (std::vector<std::uint32_t>{0, 3}));
  EXPECT_EQ(c.intensity, (std::vector<float>{10, 13}));
  EXPECT_NO_THROW(c.validate());
  write_bytes(tmp / "b.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "end_header\nnan 0 0\n1 2 3\n0 inf 0\n");
  const PointCloud p = read_point_cloud(tmp / "b.ply");
  EXPECT_EQ(p.size(), 1u);
  EXPECT_EQ(p.file_index, (std::vector<std::uint32_t>{1}));
  write_bytes(tmp / "c.xyz", "1 2 3\nNaN 1 1\n-inf 2 2\n4 5 6\n");
  const PointCloud x = read_point_cloud(tmp / "c.xyz");
  EXPECT_EQ(x.size(), 2u);
  EXPECT_EQ(x.file_points(), 4u);
  EXPECT_EQ(x.file_index, (std::vector<std::uint32_t>{0, 3}));
  write_bytes(tmp / "d.bin", floats({nan, 0, 0, 1, 1, 2, 3, 4}));
  EXPECT_EQ(read_point_cloud(tmp / "d.bin").file_index, (std::vector<std::uint32_t>{1}));
}

TEST(BadInput, UnknownExtensionIsInvalidArgument) {
  TempDir tmp;
  write_bytes(tmp / "a.las", "whatever");
  EXPECT_THROW((void)read_point_cloud(tmp / "a.las"), InvalidArgument);
  EXPECT_THROW((void)read_mesh(tmp / "a.las"), InvalidArgument);
  EXPECT_THROW(write_point_cloud(tmp / "b.las", PointCloud{}), InvalidArgument);
  EXPECT_THROW((void)read_mesh(tmp / "a.las", {.format = FileFormat::Pcd}), InvalidArgument);
}

TEST(BadInput, MissingFileIsIoErrorNamingIt) {
  try {
    (void)read_point_cloud("/nonexistent_svkit/cloud.pcd");
    FAIL();
  } catch (const FormatError&) {
    FAIL() << "a missing file is not a format problem";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_svkit/cloud.pcd"), std::string::npos);
  }
  EXPECT_THROW((void)read_mesh("/nonexistent_svkit/m.ply"), IoError);
  EXPECT_THROW((void)read_labels("/nonexistent_svkit/l.txt"), IoError);
  EXPECT_THROW((void)read_point_cloud(std::filesystem::temp_directory_path() / "."), InvalidArgument);
}

TEST(BadInput, MalformedTextLinesNameTheLine) {
  TempDir tmp;
  write_bytes(tmp / "a.xyz", "1 2 3\n4 5 6\n7 8 x\n");
  expect_format_error(tmp / "a.xyz", {"line 3", "'x'"});
  write_bytes(tmp / "b.xyz", "1 2 3\n4 5\n");
  expect_format_error(tmp / "b.xyz", {"line 2", "2 columns", "expected 3"});
  write_bytes(tmp / "c.xyz", "1 2 3 4 5\n");
  expect_format_error(tmp / "c.xyz", {"5 columns"});
  write_bytes(tmp / "d.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 2, "ascii") + "1 2 3\n4 5 six\n");
  expect_format_error(tmp / "d.pcd", {"line 13", "'six'", "'z'"});
  write_bytes(tmp / "e.ply",
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nproperty float y\nproperty float z\n"
              "end_header\n300 0 0\n");
  expect_format_error(tmp / "e.ply", {"line 8", "'300'", "uchar"});
  write_bytes(tmp / "f.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nWIBBLE 3\nDATA ascii\n");
  expect_format_error(tmp / "f.pcd", {"line 6", "WIBBLE"});
  write_bytes(tmp / "g.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n");
  expect_format_error(tmp / "g.ply", {"line 4", "float128"});
  write_bytes(tmp / "h.obj", "hello world\n");
  expect_format_error(tmp / "h.obj", {"line 1", "hello"}, true);
  write_bytes(tmp / "i.pcd", "this is not a pcd\n");
  expect_format_error(tmp / "i.pcd");
}

/// Every prefix of a valid file, and files with random bytes flipped, must
/// read or throw an svkit::Error: no crash, hang or other exception.
void expect_robust(const std::filesystem::path& dir, const std::string& name, const std::string& good, bool mesh) {
  auto attempt = [&](const std::string& bytes) {
    write_bytes(dir / name, bytes);
    try {
      if (mesh)
        (void)read_mesh(dir / name);
      else
        (void)read_point_cloud(dir / name);
    } catch (const Error&) {
    }
  };
  const std::size_t step = std::max<std::size_t>(1, good.size() / 97);
  for (std::size_t len = 0; len < good.size(); len += step) attempt(good.substr(0, len));
  std::mt19937 rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    std::string bad = good;
    for (int k = 0; k < 3; ++k)
      bad[std::uniform_int_distribution<std::size_t>(0, bad.size() - 1)(rng)] = static_cast<char>(rng());
    attempt(bad);
  }
}

TEST(BadInput, TruncatedAndCorruptedFilesNeverCrash) {
  TempDir tmp;
  PointCloud c;
  for (int i = 0; i < 50; ++i) {
    c.positions.emplace_back(i, 0.5 * i, -i);
    c.intensity.push_back(static_cast<float>(i));
    c.colors.push_back(Rgb{static_cast<std::uint8_t>(i), 2, 3});
    c.labels.push_back(i % 5);
  }
  TriangleMesh m;
  m.vertices = c.positions;
  for (std::uint32_t i = 0; i + 2 < 50; ++i) m.faces.push_back({i, i + 1, i + 2});
  m.vertex_properties.push_back({"id", VertexProperty::Type::Int32, std::vector<double>(50, 1.0)});
  struct Case {
    const char* name;
    Encoding enc;
    bool mesh;
  };
  for (const Case k : {Case{"a.pcd", Encoding::Binary, false}, Case{"b.pcd", Encoding::BinaryCompressed, false},
                       Case{"c.pcd", Encoding::Ascii, false}, Case{"d.ply", Encoding::Binary, true},
                       Case{"e.ply", Encoding::Ascii, true}, Case{"f.off", Encoding::Ascii, true},
                       Case{"g.obj", Encoding::Ascii, true}, Case{"h.xyz", Encoding::Ascii, false}}) {
    const auto good = tmp / (std::string("good_") + k.name);
    if (k.mesh)
      write_mesh(good, m, {.format = FileFormat::Auto, .encoding = k.enc});
    else
      write_point_cloud(good, c, {.format = FileFormat::Auto, .encoding = k.enc});
    expect_robust(tmp.path(), k.name, test::read_file(good), k.mesh);
  }
}

}  // namespace
}  // namespace svkit
