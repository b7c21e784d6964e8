#pragma once
// One input through one svkit reader, shared by the libFuzzer targets
// (fuzz/fuzz_<target>.cpp) and their regression test
// (tests/fuzz_regression_test.cpp, which replays tests/fuzz_regressions/).
//
// The contract checked: a reader either succeeds or throws an svkit::Error.
// Anything else is a bug and aborts, so that libFuzzer records the input:
// a crash or sanitizer report, another exception type (std::bad_alloc,
// std::length_error, ...), or a result that breaks its own invariants
// (PointCloud::validate, TriangleMesh::validate, a non-finite position), or
// a cloud that does not come back unchanged through svkit's PCD and PLY
// writers and readers.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include "../src/io/io_internal.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/pcap.h"
#include "svkit/synth.h"
#include "svkit/velodyne.h"

namespace svkit::fuzz {

/// The targets, named like the folders of fuzz/corpus and tests/fuzz_regressions.
inline const std::vector<std::string>& target_names() {
  static const std::vector<std::string> names = {"ply",    "pcd",          "xyz",  "bin",  "off",
                                                  "obj",    "labels",       "synth_labels", "pcap", "calib"};
  return names;
}

[[noreturn]] inline void fail(const std::string& target, const std::string& what) {
  std::fprintf(stderr, "svkit fuzz target '%s': %s\n", target.c_str(), what.c_str());
  std::fflush(stderr);
  std::abort();
}

inline void check_cloud(const std::string& target, const PointCloud& cloud) {
  try {
    cloud.validate();
  } catch (const std::exception& e) {
    fail(target, std::string("reader returned an invalid cloud: ") + e.what());
  }
  if (cloud.file_points() < cloud.size()) fail(target, "file_points() < size()");
  if (cloud.is_organised() && static_cast<std::uint64_t>(cloud.width) * cloud.height != cloud.file_points())
    fail(target, "organised cloud: width x height differs from the file's point count");
}

/// Writes `cloud` with svkit's PCD (binary, binary_compressed, ascii) and PLY
/// writers and reads it back: the positions must come back exactly.
inline void check_round_trip(const std::string& target, const PointCloud& cloud) {
  auto same = [&](const PointCloud& back, const char* how) {
    if (back.size() != cloud.size())
      fail(target, std::string(how) + " round trip: " + std::to_string(back.size()) + " points back, wrote " +
                       std::to_string(cloud.size()));
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (back.positions[i] != cloud.positions[i]) fail(target, std::string(how) + " round trip changed a position");
  };
  // Double: the round trip must be exact, and Precision::Auto may round
  // positions to float32 within kFloatPositionTolerance.
  constexpr Precision kExact = Precision::Double;
  try {
    for (const Encoding e : {Encoding::Binary, Encoding::BinaryCompressed, Encoding::Ascii}) {
      std::ostringstream out;
      detail::write_pcd(out, cloud, e, kExact);
      const std::string bytes = out.str();
      same(detail::read_pcd(detail::MappedFile("round_trip.pcd", bytes), nullptr), "PCD");
    }
    const detail::PlyWriteData d = detail::ply_write_data(cloud);
    for (const bool ascii : {false, true}) {
      std::ostringstream out;
      detail::write_ply(out, d, ascii, kExact);
      const std::string bytes = out.str();
      same(detail::read_ply_cloud(detail::MappedFile("round_trip.ply", bytes), nullptr), "PLY");
    }
  } catch (const std::exception& e) {
    fail(target, std::string("round trip of a cloud the reader accepted threw: ") + e.what());
  }
}

inline void check_mesh(const std::string& target, const TriangleMesh& mesh) {
  try {
    mesh.validate();
  } catch (const std::exception& e) {
    fail(target, std::string("reader returned an invalid mesh: ") + e.what());
  }
}

/// A file of this process for the readers that only take a path.
inline std::filesystem::path scratch_file(const std::string& suffix) {
  const std::filesystem::path dir =
      std::filesystem::is_directory("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
  return dir / ("svkit_fuzz_" + std::to_string(::getpid()) + suffix);
}

/// Runs `bytes` through the reader(s) of `target`. With `must_succeed` (the
/// seed files, which are valid), an svkit::Error is a failure too (for "bin",
/// when both the KITTI and the nuScenes reader reject the file).
inline void run_reader(const std::string& target, std::string_view bytes, bool must_succeed = false) {
  const detail::MappedFile file("fuzz_input." + target, bytes);
  int rejections = 0;
  std::string last_error;
  auto rejected = [&](const Error& e) {
    ++rejections;
    last_error = e.what();
  };
  auto cloud_of = [&](FileFormat f) {
    std::optional<PointCloud> cloud;
    try {
      cloud = detail::read_point_cloud(file, f, nullptr);
    } catch (const Error& e) {
      rejected(e);
      return;
    }
    check_cloud(target, *cloud);
    check_round_trip(target, *cloud);
  };
  auto mesh_of = [&](FileFormat f) {
    std::optional<TriangleMesh> mesh;
    try {
      FileInfo info;
      mesh = detail::read_mesh(file, f, &info);
      if (info.stored_points != mesh->num_vertices()) fail(target, "FileInfo.stored_points differs from the vertex count");
    } catch (const Error& e) {
      rejected(e);
      return;
    }
    check_mesh(target, *mesh);
  };
  if (target == "ply") {
    cloud_of(FileFormat::Ply);
    mesh_of(FileFormat::Ply);
  } else if (target == "pcd") {
    cloud_of(FileFormat::Pcd);
  } else if (target == "xyz") {
    cloud_of(FileFormat::Xyz);
  } else if (target == "bin") {
    cloud_of(FileFormat::KittiBin);
    cloud_of(FileFormat::NuscenesBin);
  } else if (target == "off") {
    cloud_of(FileFormat::Off);
    mesh_of(FileFormat::Off);
  } else if (target == "obj") {
    cloud_of(FileFormat::Obj);
    mesh_of(FileFormat::Obj);
  } else if (target == "labels") {
    try {
      (void)detail::read_labels(file);
    } catch (const Error& e) {
      rejected(e);
    }
  } else if (target == "synth_labels") {
    // read_synth_labels takes a path only.
    const std::filesystem::path path = scratch_file(".labels");
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    std::optional<SynthLabels> labels;
    try {
      labels = read_synth_labels(path);
    } catch (const Error& e) {
      std::error_code ec;
      std::filesystem::remove(path, ec);
      rejected(e);
    }
    std::error_code ec;
    std::filesystem::remove(path, ec);
    if (labels && labels->object.size() != labels->cls.size()) fail(target, "object and class counts differ");
  } else if (target == "pcap") {
    // Velodyne frames from a capture in memory: every packet through the
    // pcap/pcapng reader, the UDP parser and the HDL-32E/VLP-16 decoder.
    const std::span<const std::uint8_t> raw(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    try {
      VelodyneFrameReader reader(raw, VelodyneFrameParams{});
      VelodyneFrame frame;
      std::size_t frames = 0;
      while (reader.next(frame)) {
        ++frames;
        check_cloud(target, frame.cloud);
        if (frame.cloud.intensity.size() != frame.cloud.size() || frame.cloud.ring.size() != frame.cloud.size())
          fail(target, "frame without one intensity and one ring per point");
      }
      if (reader.stats().frames != frames) fail(target, "stats().frames differs from the frames returned");
      if (must_succeed && frames == 0) fail(target, "a valid capture gave no frame");
    } catch (const Error& e) {
      rejected(e);
    }
  } else if (target == "calib") {
    // ROS YAML or Velodyne XML calibration, detected from the text.
    try {
      const VelodyneCalibration c = parse_calibration(bytes, "fuzz_input.calib");
      (void)c;
    } catch (const Error& e) {
      rejected(e);
    }
  } else {
    fail(target, "unknown fuzz target");
  }
  if (must_succeed && rejections > (target == "bin" ? 1 : 0)) fail(target, "a valid file was rejected: " + last_error);
}

}  // namespace svkit::fuzz
