// Determinism and failure safety of every svkit command, end to end:
// - each command's output files are byte-identical for --threads 1, 2 and 8
//   and across two runs with the same arguments (JSON reports compared
//   without their timings and echoed thread count, the only fields allowed to
//   differ; stdout too, for the commands that print JSON);
// - a failing run (invalid input, bad parameter, output in a missing folder)
//   leaves an existing output file untouched and writes nothing else in the
//   output's folder (svkit writes to a temporary file and renames it).
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using svkit::test::run_svkit;
using svkit::test::TempDir;

const fs::path kFrame = svkit::test::data_path("lidar/251370668.pcd");
const fs::path kBunny = svkit::test::data_path("registration/bun0.pcd");

using svkit::test::q;

/// A JSON report without what may differ between runs: timings ("ms",
/// "*_ms", "timing_ms") and the thread count it echoes.
void drop_run_fields(nlohmann::ordered_json& j) {
  if (j.is_array()) {
    for (auto& v : j) drop_run_fields(v);
    return;
  }
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end();) {
    const std::string& k = it.key();
    if (k == "ms" || k == "threads" || (k.size() > 3 && k.ends_with("_ms"))) {
      it = j.erase(it);
    } else {
      drop_run_fields(it.value());
      ++it;
    }
  }
}

/// `s` with every occurrence of `from` replaced by `to`.
std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size()) s.replace(p, from.size(), to);
  return s;
}

/// Every file of `dir` (name -> bytes); JSON files without their timings and
/// with the folder's own name replaced by "{out}".
std::map<std::string, std::string> contents(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string bytes = svkit::test::read_file(e.path());
    if (e.path().extension() == ".json") {
      nlohmann::ordered_json j = nlohmann::ordered_json::parse(replace_all(bytes, dir.string(), "{out}"));
      drop_run_fields(j);
      bytes = j.dump(1);
    }
    out[e.path().filename().string()] = std::move(bytes);
  }
  return out;
}

/// Runs `args` (with "{out}" standing for a fresh output folder, and
/// "{threads}" for the thread count) once per thread count plus once more
/// with the first, and expects the same files and stdout every time.
void expect_deterministic(const std::string& args, const std::vector<int>& threads,
                          std::size_t expected_files) {
  std::map<std::string, std::string> first;
  std::string first_stdout;
  std::vector<int> runs = threads;
  runs.push_back(threads.front());  // and a second run, same arguments
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const TempDir dir;
    std::string a = args;
    a = replace_all(a, "{out}", dir.path().string());
    a = replace_all(a, "{threads}", std::to_string(runs[r]));
    const auto res = run_svkit(a);
    ASSERT_EQ(res.exit_code, 0) << a << "\n" << res.err;
    auto files = contents(dir.path());
    ASSERT_EQ(files.size(), expected_files) << a;
    if (r == 0) {
      first = std::move(files);
      first_stdout = res.out;
      for (const auto& [name, bytes] : first) EXPECT_FALSE(bytes.empty()) << name;
      if (expected_files == 0) {
        EXPECT_FALSE(res.out.empty()) << a << ": no output";
      }
      continue;
    }
    EXPECT_EQ(res.out, first_stdout) << a;
    for (const auto& [name, bytes] : first) {
      ASSERT_TRUE(files.count(name)) << a << ": no " << name;
      EXPECT_TRUE(files[name] == bytes) << a << ": " << name << " differs from the run with --threads "
                                        << runs.front() << " (" << files[name].size() << " vs " << bytes.size()
                                        << " bytes)";
    }
  }
}

const std::vector<int> kThreads = {1, 2, 8};
const std::vector<int> kOneThreadCount = {0};  // commands without --threads: two runs

TEST(Determinism, MeshOnARealFrame) {
  expect_deterministic("mesh " + q(kFrame) + " -o '{out}/m.ply' --supervoxels '{out}/s.txt' --report '{out}/r.json'"
                       " --threads {threads} -q", kThreads, 3);
}

TEST(Determinism, NormalsPcaOnARealFrameAndJetOnTheBunny) {
  expect_deterministic("normals " + q(kFrame) + " -o '{out}/n.pcd' --threads {threads} -q", kThreads, 1);
  expect_deterministic("normals " + q(kBunny) + " -o '{out}/n.ply' --method jet -k 12 --threads {threads} -q",
                       kThreads, 1);
}

TEST(Determinism, FilterEveryStep) {
  expect_deterministic("filter " + q(kFrame) + " -o '{out}/f.pcd' --remove-plane 0.2 --sor 16,1 --voxel 0.2 "
                       "--report '{out}/r.json' --threads {threads} -q", kThreads, 2);
  // Radius outliers on the small cloud: on the frame it takes seconds (and
  // minutes under the sanitizers).
  expect_deterministic("filter " + q(kBunny) + " -o '{out}/f.ply' --radius-outliers 0.01,3 --sor 8,0.5 "
                       "--report '{out}/r.json' --threads {threads} -q", kThreads, 2);
}

TEST(Determinism, ConvertEveryEncoding) {
  expect_deterministic("convert " + q(kFrame) + " '{out}/c.pcd' --encoding compressed -q", kOneThreadCount, 1);
  expect_deterministic("convert " + q(kFrame) + " '{out}/c.ply' --encoding ascii -q", kOneThreadCount, 1);
  expect_deterministic("convert " + q(kBunny) + " '{out}/c.xyz' -q", kOneThreadCount, 1);
}

TEST(Determinism, SynthLidar) {
  expect_deterministic("synth lidar -o '{out}/s.pcd' --labels '{out}/s.labels' --report '{out}/r.json' --seed 7 "
                       "--threads {threads} -q", kThreads, 3);
}

TEST(Determinism, SegmentAndEvalOfAMosdScene) {
  const fs::path scene = svkit::test::data_path("tabletop/test34.pcd");
  expect_deterministic("segment " + q(scene) + " -o '{out}/s.ply' --labels '{out}/s.txt' --report '{out}/r.json'"
                       " --voxel 0.0075 --seed 0.03 --threads {threads} -q", kThreads, 3);
  const TempDir dir;
  const fs::path labels = dir / "s.txt";
  const auto seg = run_svkit("segment " + q(scene) + " -o " + q(dir / "s.ply") + " --labels " + q(labels) +
                             " --voxel 0.0075 --seed 0.03 -q");
  ASSERT_EQ(seg.exit_code, 0) << seg.err;
  expect_deterministic("eval --gt " + q(scene) + " --pred " + q(labels) + " --background-below 10 --json",
                       kOneThreadCount, 0);
}

TEST(Determinism, SynthBinRegisterAndLocalize) {
  expect_deterministic("synth bin --parts 4 --width 320 --height 240 -o '{out}/b.ply' --labels '{out}/b.txt'"
                       " --poses '{out}/p.json' --threads {threads} -q", kThreads, 3);
  const TempDir dir;
  const auto pile = run_svkit("synth bin --parts 4 --width 320 --height 240 -o " + q(dir / "b.ply") + " --labels " +
                              q(dir / "b.txt") + " --template-cloud " + q(dir / "t.ply") + " -q");
  ASSERT_EQ(pile.exit_code, 0) << pile.err;
  expect_deterministic("localize " + q(dir / "b.ply") + " --labels " + q(dir / "b.txt") + " --template " +
                       q(dir / "t.ply") + " -o '{out}/poses.json' --voxel 2 --threads {threads} -q", kThreads, 1);
  expect_deterministic("register " + q(svkit::test::data_path("registration/chef.pcd")) + " " +
                       q(svkit::test::data_path("registration/rs1.pcd")) + " -o '{out}/T.txt' --report '{out}/r.json'"
                       " --voxel 0.005 --normal-radius 0.01 --feature-radius 0.025 --max-distance 0.0125"
                       " --iterations 5000 --seed 1 --threads {threads} -q", kThreads, 2);
}

TEST(Determinism, RenderStatsAndInfoOfAMesh) {
  const TempDir dir;
  const fs::path mesh = dir / "m.ply";
  const auto r = run_svkit("mesh " + q(kFrame) + " -o " + q(mesh) + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_deterministic("render " + q(mesh) + " -o '{out}/r.png' --width 320 --height 200 --wireframe --points " +
                       q(kFrame) + " -q", kOneThreadCount, 1);
  // stdout is compared as well: the JSON figures of stats and info.
  expect_deterministic("stats " + q(mesh) + " --json", kOneThreadCount, 0);
  expect_deterministic("info " + q(kFrame) + " --json", kOneThreadCount, 0);
}

// ---- failing runs ----------------------------------------------------------

const std::string kSentinel = "an output file from an earlier run\n";

/// A folder with an input file `bad.pcd` (not a PCD), a valid cloud and a
/// mesh, and the existing output files the failing runs must not touch.
struct FailureFolder {
  TempDir dir;
  FailureFolder() {
    std::ofstream(dir / "bad.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 9\n"
                                      "POINTS 9\nDATA binary\n\x01\x02";
    std::ofstream(dir / "bad.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n";
    for (const char* name : {"out.pcd", "out.ply", "out.png", "out.json", "out.txt", "out.labels"})
      std::ofstream(dir / name) << kSentinel;
  }
  /// Runs `args` ({dir} = this folder), expects `exit_code`, and that the
  /// folder holds exactly what it held before.
  void expect_failure_leaves_folder(const std::string& args, int exit_code) {
    const auto before = contents_raw();
    std::string a = args;
    a = replace_all(a, "{dir}", dir.path().string());
    const auto r = run_svkit(a);
    EXPECT_EQ(r.exit_code, exit_code) << a << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << a << ": no message";
    const auto after = contents_raw();
    EXPECT_EQ(after.size(), before.size()) << a << ": files were added or removed";
    for (const auto& [name, bytes] : after) {
      ASSERT_TRUE(before.count(name)) << a << ": wrote " << name;
      EXPECT_EQ(bytes, before.at(name)) << a << ": changed " << name;
    }
  }
  std::map<std::string, std::string> contents_raw() const {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir.path()))
      out[fs::relative(e.path(), dir.path()).string()] = e.is_regular_file() ? svkit::test::read_file(e.path()) : "";
    return out;
  }
};

TEST(FailedRuns, InvalidInputLeavesExistingOutputsAndWritesNothingElse) {
  FailureFolder f;
  f.expect_failure_leaves_folder("convert '{dir}/bad.pcd' '{dir}/out.ply' -q", 2);
  f.expect_failure_leaves_folder("convert '{dir}/bad.ply' '{dir}/out.pcd' -q", 2);
  f.expect_failure_leaves_folder("filter '{dir}/bad.pcd' -o '{dir}/out.pcd' --voxel 0.2 --report '{dir}/out.json' -q",
                                 2);
  f.expect_failure_leaves_folder("normals '{dir}/bad.pcd' -o '{dir}/out.pcd' -q", 2);
  f.expect_failure_leaves_folder("mesh '{dir}/bad.pcd' -o '{dir}/out.ply' --report '{dir}/out.json' "
                                 "--supervoxels '{dir}/out.txt' -q", 2);
  f.expect_failure_leaves_folder("render '{dir}/bad.ply' -o '{dir}/out.png' -q", 2);
  f.expect_failure_leaves_folder("stats '{dir}/bad.ply' --json", 2);
}

TEST(FailedRuns, BadParametersLeaveExistingOutputsAndWriteNothingElse) {
  FailureFolder f;
  f.expect_failure_leaves_folder("filter " + q(kBunny) + " -o '{dir}/out.pcd' --voxel -1 -q", 1);
  f.expect_failure_leaves_folder("normals " + q(kBunny) + " -o '{dir}/out.pcd' -k 2 -q", 1);
  f.expect_failure_leaves_folder("mesh " + q(kFrame) + " -o '{dir}/out.ply' --voxel 0 --report '{dir}/out.json' -q",
                                 1);
  f.expect_failure_leaves_folder("synth lidar -o '{dir}/out.pcd' --labels '{dir}/out.labels' --dropout 1 -q", 1);
  f.expect_failure_leaves_folder("render " + q(kBunny) + " -o '{dir}/out.png' --supersample 9 -q", 1);
}

TEST(FailedRuns, OutputInAMissingFolderCreatesNothing) {
  FailureFolder f;
  f.expect_failure_leaves_folder("convert " + q(kBunny) + " '{dir}/missing/out.ply' -q", 2);
  f.expect_failure_leaves_folder("normals " + q(kBunny) + " -o '{dir}/missing/out.pcd' -q", 2);
  f.expect_failure_leaves_folder("filter " + q(kBunny) + " -o '{dir}/missing/out.pcd' --voxel 0.01 -q", 2);
  f.expect_failure_leaves_folder("synth lidar -o '{dir}/missing/out.pcd' --labels '{dir}/out.labels' -q", 2);
}

}  // namespace
