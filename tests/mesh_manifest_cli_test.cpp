// `svkit mesh --manifest FILE --shard I/N -o OUT`: the shards of a manifest
// together give the meshes of `svkit mesh` on all its frames; frames already
// meshed are skipped; a failing frame fails the run but not the others.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::q;
using test::read_file;
using test::run_svkit;

const fs::path kFrameA = test::data_path("lidar/251370668.pcd");
const fs::path kFrameB = test::data_path("lidar/251371071.pcd");

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A folder with three frames (the two real ones and a copy) and a manifest
// listing them with a comment, a blank line and a relative path.
struct Manifest {
  test::TempDir dir;
  Manifest() {
    fs::create_directories(dir / "frames");
    fs::copy_file(kFrameA, dir / "frames" / "a.pcd");
    fs::copy_file(kFrameB, dir / "frames" / "b.pcd");
    fs::copy_file(kFrameA, dir / "frames" / "c.pcd");
    write_text(dir / "frames.txt", "# three frames\nframes/a.pcd\n\n  frames/b.pcd  \n" + (dir / "frames" / "c.pcd").string() + "\n");
  }
};

TEST(MeshManifestCli, ShardsTogetherGiveTheMeshesOfOneRun) {
  const Manifest m;
  const auto& dir = m.dir;
  ASSERT_EQ(run_svkit("mesh " + q(dir / "frames") + " -o " + q(dir / "whole") + " --quiet").exit_code, 0);
  for (const char* shard : {"0/2", "1/2"}) {
    const auto r = run_svkit("mesh --manifest " + q(dir / "frames.txt") + " --shard " + shard + " -o " +
                             q(dir / "out") + " --supervoxels " + q(dir / "labels"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(std::string("shard ") + shard), std::string::npos) << r.out;
  }
  for (const char* stem : {"a", "b", "c"}) {
    EXPECT_EQ(read_file(dir / "out" / (std::string(stem) + ".ply")), read_file(dir / "whole" / (std::string(stem) + ".ply")))
        << stem;
    EXPECT_TRUE(fs::exists(dir / "labels" / (std::string(stem) + ".txt"))) << stem;
  }
}

TEST(MeshManifestCli, FramesAlreadyMeshedAreSkippedAndHalfDoneOnesRedone) {
  const Manifest m;
  const auto& dir = m.dir;
  const std::string args = "mesh --manifest " + q(dir / "frames.txt") + " -o " + q(dir / "out") + " --supervoxels " +
                           q(dir / "labels");
  ASSERT_EQ(run_svkit(args).exit_code, 0);
  const std::string b_mesh = read_file(dir / "out" / "b.ply");
  // b as a killed run can leave it: the mesh renamed into place, its labels not yet.
  fs::remove(dir / "labels" / "b.txt");
  write_text(dir / "out" / "a.ply", "kept\n");  // "done": a second run must not touch it
  const auto r = run_svkit(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("meshed 1, skipped 2"), std::string::npos) << r.out;
  EXPECT_EQ(read_file(dir / "out" / "a.ply"), "kept\n");
  EXPECT_EQ(read_file(dir / "out" / "b.ply"), b_mesh);
  EXPECT_TRUE(fs::exists(dir / "labels" / "b.txt"));
}

TEST(MeshManifestCli, AFailingFrameIsReportedAndTheOthersAreMeshed) {
  const Manifest m;
  const auto& dir = m.dir;
  write_text(dir / "frames" / "bad.pcd", "# .PCD v0.7\nFIELDS x y z\nnot a header\n");
  write_text(dir / "frames.txt", "frames/a.pcd\nframes/bad.pcd\nframes/missing.pcd\nframes/b.pcd\n");
  const auto r = run_svkit("mesh --manifest " + q(dir / "frames.txt") + " -o " + q(dir / "out"));
  EXPECT_EQ(r.exit_code, 2) << r.err;  // a format error, as for one bad input
  EXPECT_NE(r.err.find("bad.pcd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("missing.pcd"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("meshed 2, skipped 0 (done before), failed 2"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir / "out" / "a.ply"));
  EXPECT_TRUE(fs::exists(dir / "out" / "b.ply"));
  EXPECT_FALSE(fs::exists(dir / "out" / "bad.ply"));
}

TEST(MeshManifestCli, BadShardsAndManifestsAreUsageErrors) {
  const Manifest m;
  const auto& dir = m.dir;
  const std::string base = "mesh --manifest " + q(dir / "frames.txt") + " -o " + q(dir / "out") + " --quiet --shard ";
  for (const char* shard : {"2/2", "1", "a/2", "0/0", "1/2/3"}) {
    const auto r = run_svkit(base + shard);
    EXPECT_EQ(r.exit_code, 1) << shard;
    EXPECT_NE(r.err.find("--shard"), std::string::npos) << shard << ": " << r.err;
  }
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " --manifest " + q(dir / "frames.txt") + " -o " + q(dir / "o") +
                      " --quiet").exit_code,
            1);
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " --shard 0/2 -o " + q(dir / "o.ply") + " --quiet").exit_code, 1);
  EXPECT_EQ(run_svkit("mesh -o " + q(dir / "o.ply") + " --quiet").exit_code, 1);
  EXPECT_EQ(run_svkit("mesh --manifest " + q(dir / "none.txt") + " -o " + q(dir / "o") + " --quiet").exit_code, 2);
  write_text(dir / "empty.txt", "# nothing\n\n");
  EXPECT_EQ(run_svkit("mesh --manifest " + q(dir / "empty.txt") + " -o " + q(dir / "o") + " --quiet").exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace svkit
