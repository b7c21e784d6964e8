// Every numeric option of every command at the edges of its valid range and
// just beyond (0, negative, NaN, inf, 1e300, absurd counts), through the CLI
// on small inputs: each run must either exit 0 with output files free of NaN
// and inf, or exit 1 with a message naming the parameter and no output file.
// Never a signal, a hang (each run is killed after 60 s), another exit code or
// a NaN in a file. One test per command walks its table, so each ctest process
// makes only the inputs it needs. Table and findings: doc/robustness.md
// ("Parameters at and beyond their range").
//
// Then every Params struct's to_json(): one key per field, and each field, changed
// alone, changes its own key and no other.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/eval.h"
#include "svkit/fpfh.h"
#include "svkit/io.h"
#include "svkit/ground.h"
#include "svkit/lidar_mesh.h"
#include "svkit/metrics.h"
#include "svkit/normals.h"
#include "svkit/outliers.h"
#include "svkit/parallel.h"
#include "svkit/pcap.h"
#include "svkit/plane.h"
#include "svkit/registration.h"
#include "svkit/render.h"
#include "svkit/segment.h"
#include "svkit/sharp.h"
#include "svkit/supervoxels.h"
#include "svkit/surface.h"
#include "svkit/synth.h"
#include "svkit/synth_bin.h"
#include "svkit/velodyne.h"
#include "svkit/voxel_grid.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::q;

// Ok: exit 0, valid outputs. Usage: exit 1, a message naming the parameter, no
// output. Either: one of the two. NoResult: exit 3 (the documented algorithm
// failure, e.g. no pose found from one voxel), a message, no output.
enum class Expect { Ok, Usage, Either, NoResult };

struct Case {
  const char* option;  // as written on the command line
  const char* value;   // passed as option=value (so "-1" stays a value)
  Expect expect;
  const char* names = "";  // for Usage/Either: the message must contain this (case-insensitive)
};

constexpr Expect kOk = Expect::Ok;
constexpr Expect kUsage = Expect::Usage;
constexpr Expect kEither = Expect::Either;
constexpr Expect kNoResult = Expect::NoResult;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// The CLI under `timeout`: a hang is exit code 137 (SIGKILL), a crash 128 + signal.
test::CommandResult run_limited(const std::string& args) {
  const test::TempDir tmp;
  const std::string cmd = std::string("timeout -s KILL 60 '") + SVKIT_CLI + "' " + args + " >" + q(tmp / "out") +
                          " 2>" + q(tmp / "err");
  const int status = std::system(cmd.c_str());
  test::CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = test::read_file(tmp / "out");
  r.err = test::read_file(tmp / "err");
  return r;
}

// Every number in a JSON document finite, no null (nlohmann writes NaN as null).
void expect_finite_json(const nlohmann::json& j, const std::string& where) {
  if (j.is_null()) ADD_FAILURE() << where << ": null (a NaN?)";
  if (j.is_number_float()) {
    EXPECT_TRUE(std::isfinite(j.get<double>())) << where;
  }
  if (j.is_structured())
    for (const auto& [key, value] : j.items()) expect_finite_json(value, where + "/" + key);
}

void expect_no_nan_text(const std::string& text, const std::string& where) {
  const std::string t = lower(text);
  EXPECT_EQ(t.find("nan"), std::string::npos) << where;
  EXPECT_EQ(t.find("inf"), std::string::npos) << where;
}

template <class Vec>
void expect_finite_points(const std::vector<Vec>& v, const std::string& where) {
  const auto bad = std::count_if(v.begin(), v.end(), [](const Vec& p) { return !p.allFinite(); });
  EXPECT_EQ(bad, 0) << where;
}

// Every file the run wrote, read back: clouds and meshes finite (and no point
// dropped as invalid on reading), JSON finite, text without nan/inf, PNG signed.
void expect_valid_outputs(const fs::path& dir, const std::string& where) {
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const fs::path& p = entry.path();
    const std::string ext = p.extension().string(), at = where + " " + p.filename().string();
    if (ext == ".ply" || ext == ".pcd") {
      FileInfo info;
      const PointCloud c = read_point_cloud(p, {}, &info);
      EXPECT_EQ(c.size(), c.file_points()) << at << ": points dropped as NaN on reading";
      expect_finite_points(c.positions, at + " positions");
      expect_finite_points(c.normals, at + " normals");
      EXPECT_TRUE(std::all_of(c.intensity.begin(), c.intensity.end(), [](float x) { return std::isfinite(x); })) << at;
      if (ext == ".ply" && info.faces > 0) {
        const TriangleMesh m = read_mesh(p);
        EXPECT_NO_THROW(m.validate()) << at;
        expect_finite_points(m.vertices, at + " vertices");
        expect_finite_points(m.vertex_normals, at + " vertex normals");
        for (const auto& prop : m.vertex_properties)
          EXPECT_TRUE(std::all_of(prop.values.begin(), prop.values.end(), [](double x) { return std::isfinite(x); }))
              << at << " " << prop.name;
      }
    } else if (ext == ".json") {
      expect_finite_json(nlohmann::json::parse(test::read_file(p)), at);
    } else if (ext == ".png") {
      EXPECT_EQ(test::read_file(p).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << at;
    } else {
      expect_no_nan_text(test::read_file(p), at);
    }
  }
}

// Runs `base` (with {out} replaced by a fresh folder) plus each case's option.
// `json_stdout`: the command prints JSON on stdout, checked like a file.
void run_table(const std::string& base, const std::vector<Case>& cases, bool json_stdout = false) {
  for (const Case& c : cases) {
    const test::TempDir out;
    std::string args = base;
    for (std::size_t at; (at = args.find("{out}")) != std::string::npos;) args.replace(at, 5, out.path().string());
    args += std::string(" '") + c.option + "=" + c.value + "'";
    const std::string where = std::string(c.option) + "=" + c.value;
    SCOPED_TRACE(where);
    const auto r = run_limited(args);
    if (!(r.exit_code == 0 || r.exit_code == 1 || (r.exit_code == 3 && c.expect == kNoResult))) {
      ADD_FAILURE() << "exit " << r.exit_code << " (137 = killed after 60 s, > 128 = signal)\n" << r.err;
      continue;
    }
    if (c.expect == kOk) {
      EXPECT_EQ(r.exit_code, 0) << r.err;
    } else if (c.expect == kUsage) {
      EXPECT_EQ(r.exit_code, 1) << "expected a usage error";
    } else if (c.expect == kNoResult) {
      EXPECT_EQ(r.exit_code, 3) << "expected no result (exit 3)";
    }
    if (r.exit_code == 3) {  // a report of the failed run may be written (success false)
      EXPECT_NE(lower(r.err).find(lower(c.names)), std::string::npos) << r.err;
      expect_valid_outputs(out.path(), where);
      EXPECT_FALSE(fs::exists(out / "p.txt")) << "pose written after a failure";
    } else if (r.exit_code == 0) {
      expect_valid_outputs(out.path(), where);
      if (json_stdout) expect_finite_json(nlohmann::json::parse(r.out), where + " stdout");
    } else {
      EXPECT_NE(lower(r.err).find(lower(c.names)), std::string::npos) << "message should name '" << c.names << "'\n"
                                                                        << r.err;
      EXPECT_TRUE(fs::is_empty(out.path())) << "a failed run left files";
    }
  }
}

// Inputs, made once per test process on first use.
struct Inputs {
  test::TempDir dir;
  fs::path lidar, bin, bin_labels, tee, mesh, pred_labels, capture;
};

Inputs& inputs() {
  static const std::unique_ptr<Inputs> in = [] {
    auto p = std::make_unique<Inputs>();
    p->lidar = p->dir / "lidar.pcd";  // 11,348 points of a synthetic HDL-32E frame
    p->bin = p->dir / "bin.ply";      // ~19,000 points of a 4-part pile, mm
    p->bin_labels = p->dir / "bin.labels";
    p->tee = p->dir / "tee.ply";
    p->mesh = p->dir / "mesh.ply";
    p->pred_labels = p->dir / "pred.labels";
    p->capture = p->dir / "frame.pcap";
    return p;
  }();
  return *in;
}

const fs::path& lidar() {
  Inputs& in = inputs();
  if (!fs::exists(in.lidar)) {
    const auto r = test::run_svkit("synth lidar -o " + q(in.lidar) + " --azimuth-steps 400 -q");
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
  return in.lidar;
}

const Inputs& bin() {
  Inputs& in = inputs();
  if (!fs::exists(in.bin)) {
    const auto r = test::run_svkit("synth bin -o " + q(in.bin) + " --labels " + q(in.bin_labels) + " --template " +
                                   q(in.tee) + " --width 160 --height 120 --parts 4 -q");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    // A prediction that differs from the ground truth: labels shifted by one.
    std::ifstream gt(in.bin_labels);
    std::ofstream pred(in.pred_labels);
    for (long l; gt >> l;) pred << (l + 1) % 6 << '\n';
  }
  return in;
}

const fs::path& mesh() {
  Inputs& in = inputs();
  if (!fs::exists(in.mesh)) {
    const auto r = test::run_svkit("mesh " + q(lidar()) + " -o " + q(in.mesh) + " -q");
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
  return in.mesh;
}

// One HDL-32E revolution (data/lidar frame A) as a pcap capture.
const fs::path& capture() {
  Inputs& in = inputs();
  if (!fs::exists(in.capture)) {
    const PointCloud frame = read_point_cloud(test::data_path("lidar/251370668.pcd"));
    std::ofstream out(in.capture, std::ios::binary);
    VelodyneCaptureWriter w(out);
    for (const VelodyneFiringData& f : firings_from_ordered_frame(frame, default_calibration(VelodyneModel::Hdl32e)))
      w.add(f);
  }
  return in.capture;
}

// Every command that has --threads: 0 = all, 1, far more than the cores; below 0 and not an integer.
std::vector<Case> with_threads(std::vector<Case> cases) {
  cases.insert(cases.end(), {{"--threads", "1", kOk},
                             {"--threads", "100000", kOk},
                             {"--threads", "-1", kUsage, "thread"},
                             {"--threads", "2147483648", kUsage, "--threads"},
                             {"--threads", "nan", kUsage, "--threads"}});
  return cases;
}

TEST(Params, Info) {
  run_table("info --json " + q(capture()), {{"--port", "0", kOk},
                                            {"--port", "65535", kOk},
                                            {"--port", "65536", kUsage, "--port"},
                                            {"--port", "-1", kUsage, "--port"},
                                            {"--cut-angle", "0", kOk},
                                            {"--cut-angle", "359.99", kOk},
                                            {"--cut-angle", "360", kUsage, "cut"},
                                            {"--cut-angle", "-0.01", kUsage, "cut"},
                                            {"--cut-angle", "nan", kUsage, "cut"},
                                            {"--cut-angle", "inf", kUsage, "cut"},
                                            {"--cut-angle", "1e300", kUsage, "cut"}},
            /*json_stdout=*/true);
}

TEST(Params, Convert) {
  run_table("convert " + q(capture()) + " {out}/frames -q", {{"--every", "1", kOk},
                                                             {"--every", "1000000000", kOk},
                                                             {"--every", "0", kUsage, "every"},
                                                             {"--every", "-1", kUsage, "--every"},
                                                             {"--every", "18446744073709551616", kUsage, "--every"},
                                                             {"--frames", "0:1000000000", kOk},
                                                             {"--frames", "5:2", kUsage, "frames"},
                                                             {"--frames", "-1", kUsage, "frames"},
                                                             {"--frames", "99999999999999999999", kUsage, "frames"}});
}

TEST(Params, Filter) {
  const std::string in = q(lidar());
  run_table("filter " + in + " -o {out}/f.pcd --report {out}/r.json -q",
            {{"--remove-plane", "0.05", kOk},
             {"--remove-plane", "1e-300", kOk},
             {"--remove-plane", "1e300", kOk},
             {"--remove-plane", "0", kUsage, "distance"},
             {"--remove-plane", "-1", kUsage, "distance"},
             {"--remove-plane", "nan", kUsage, "distance"},
             {"--remove-plane", "inf", kUsage, "distance"},
             {"--sor", "1,0", kOk},
             {"--sor", "6,1e300", kOk},
             {"--sor", "0,1", kUsage, "k must"},
             {"--sor", "-1,1", kUsage, "k must"},
             {"--sor", "256,1", kOk},
             {"--sor", "257,1", kUsage, "k must"},
             {"--sor", "100000,1", kUsage, "k must"},
             {"--sor", "6,-1", kUsage, "std"},
             {"--sor", "6,nan", kUsage, "--sor"},
             {"--sor", "6,inf", kUsage, "--sor"},
             {"--radius-outliers", "0.5,1", kOk},
             {"--radius-outliers", "1e-300,1", kOk},
             {"--radius-outliers", "1e300,4", kOk},
             {"--radius-outliers", "0,4", kUsage, "radius"},
             {"--radius-outliers", "-1,4", kUsage, "radius"},
             {"--radius-outliers", "nan,4", kUsage, "--radius-outliers"},
             {"--radius-outliers", "inf,4", kUsage, "--radius-outliers"},
             {"--radius-outliers", "0.5,0", kUsage, "min_neighbors"},
             {"--radius-outliers", "0.5,-1", kUsage, "min_neighbors"},
             {"--radius-outliers", "0.5,100000", kUsage, "min_neighbors"},
             {"--voxel", "1000", kOk},  // one voxel larger than the cloud
             {"--voxel", "1e300", kOk},
             {"--voxel", "0.001", kOk},
             {"--voxel", "1e-300", kUsage, "voxel"},  // more voxels per axis than an index holds
             {"--voxel", "0", kUsage, "voxel"},
             {"--voxel", "-1", kUsage, "voxel"},
             {"--voxel", "nan", kUsage, "voxel"},
             {"--voxel", "inf", kUsage, "voxel"}});
  run_table("filter " + in + " -o {out}/f.pcd --remove-plane 0.1 -q",
            with_threads({{"--plane-iterations", "1", kOk},
                          {"--plane-iterations", "0", kUsage, "iterations"},
                          {"--plane-iterations", "-1", kUsage, "iterations"},
                          {"--plane-seed", "0", kOk},
                          {"--plane-seed", "4294967295", kOk},
                          {"--plane-seed", "18446744073709551615", kOk},
                          {"--plane-seed", "1.5", kUsage, "--plane-seed"},
                          {"--plane-seed", "-1", kUsage, "--plane-seed"},
                          {"--plane-seed", "18446744073709551616", kUsage, "--plane-seed"}}));
}

TEST(Params, Normals) {
  run_table("normals " + q(lidar()) + " -o {out}/n.ply -q",
            with_threads({{"--k", "3", kOk},
                          {"--k", "256", kOk},
                          {"--k", "257", kUsage, "k must"},
                          {"--k", "100000", kUsage, "k must"},
                          {"--k", "2", kUsage, "k must"},
                          {"--k", "0", kUsage, "k must"},
                          {"--k", "-1", kUsage, "k"},
                          {"--radius", "0", kOk},
                          {"--radius", "1e-300", kOk},  // no neighbour in range: a fallback normal, finite
                          {"--radius", "1e300", kOk},
                          {"--radius", "-1", kUsage, "radius"},
                          {"--radius", "nan", kUsage, "radius"},
                          {"--radius", "inf", kUsage, "radius"},
                          {"--viewpoint", "1e300,0,0", kOk},
                          {"--viewpoint", "nan,0,0", kUsage, "--viewpoint"},
                          {"--viewpoint", "inf,0,0", kUsage, "--viewpoint"},
                          {"--viewpoint", "1,2", kUsage, "--viewpoint"}}));
}

TEST(Params, Mesh) {
  run_table("mesh " + q(lidar()) + " -o {out}/m.ply --report {out}/r.json --supervoxels {out}/s.txt --classes {out}/c.txt -q",
            with_threads({{"--voxel", "0.05", kOk},
                           {"--max-slope", "0", kOk},
                           {"--max-slope", "89.9", kOk},
                           {"--max-slope", "90", kUsage, "max_slope_deg"},
                           {"--max-slope", "-1", kUsage, "max_slope_deg"},
                           {"--max-slope", "nan", kUsage, "max_slope_deg"},
                           {"--max-step", "0", kOk},
                           {"--max-step", "1e300", kOk},
                           {"--max-step", "-0.1", kUsage, "max_step"},
                           {"--max-step", "inf", kUsage, "max_step"},
                           {"--sensor-height", "0", kOk},
                           {"--sensor-height", "1e300", kOk},
                           {"--sensor-height", "-1", kUsage, "sensor_height"},
                           {"--sensor-height", "nan", kUsage, "sensor_height"},
                           {"--voxel", "1", kOk},  // = the default seed
                           {"--voxel", "1000", kUsage, "seed"},  // larger than the seed
                           {"--voxel", "1e-300", kUsage, "voxel"},
                           {"--voxel", "0", kUsage, "voxel"},
                           {"--voxel", "-1", kUsage, "voxel"},
                           {"--voxel", "nan", kUsage, "voxel"},
                           {"--voxel", "inf", kUsage, "voxel"},
                           {"--seed", "0.2", kOk},  // = the voxel
                           {"--seed", "1000", kOk},  // one seed larger than the cloud
                           {"--seed", "1e300", kOk},
                           {"--seed", "0.1", kUsage, "seed"},  // smaller than the voxel
                           {"--seed", "0", kUsage, "seed"},
                           {"--seed", "nan", kUsage, "seed"},
                           {"--seed", "inf", kUsage, "seed"},
                           {"--max-edge", "1e-300", kOk},
                           {"--max-edge", "1e300", kOk},
                           {"--max-edge", "0", kUsage, "max edge"},
                           {"--max-edge", "-1", kUsage, "max edge"},
                           {"--max-edge", "nan", kUsage, "max edge"},
                           {"--max-edge", "inf", kUsage, "max edge"},
                           {"--sharp-threshold", "0", kOk},
                           {"--sharp-threshold", "1", kOk},
                           {"--sharp-threshold", "-0.1", kUsage, "sharp"},
                           {"--sharp-threshold", "1.1", kUsage, "sharp"},
                           {"--sharp-threshold", "nan", kUsage, "sharp"},
                           {"--sensor", "1e300,0,0", kOk},
                           {"--sensor", "nan,0,0", kUsage, "--sensor"},
                           {"--normal-k", "3", kOk},
                           {"--normal-k", "256", kOk},
                           {"--normal-k", "257", kUsage, "normal_k"},
                           {"--normal-k", "2", kUsage, "normal_k"},
                           {"--reliable-factor", "0", kOk},
                           {"--reliable-factor", "1e300", kOk},
                           {"--reliable-factor", "-1", kUsage, "reliable"},
                           {"--reliable-factor", "nan", kUsage, "reliable"},
                           {"--min-range", "0", kOk},
                           {"--min-range", "1e300", kOk},  // every point a no-return: empty mesh
                           {"--min-range", "-1", kUsage, "min range"},
                           {"--min-range", "inf", kUsage, "min range"}}));
}

TEST(Params, Stats) {
  // stats has no numeric option: its mesh input read back as mesh, and an unknown format named.
  run_table("stats --json " + q(mesh()), {{"--input-format", "ply", kOk}, {"--input-format", "pdc", kUsage, "pdc"}},
            /*json_stdout=*/true);
}

TEST(Params, SynthLidar) {
  const std::string base = "synth lidar -o {out}/s.pcd --labels {out}/s.labels --report {out}/r.json -q";
  run_table(base, {{"--azimuth-steps", "1", kOk},
                   {"--azimuth-steps", "0", kUsage, "azimuth"},
                   {"--azimuth-steps", "-1", kUsage, "azimuth"}});
  run_table(base + " --azimuth-steps 300",
            with_threads({{"--seed", "0", kOk},
                          {"--seed", "18446744073709551615", kOk},
                          {"--seed", "1.5", kUsage, "--seed"},
                          {"--seed", "-1", kUsage, "--seed"},
                          {"--seed", "18446744073709551616", kUsage, "--seed"},
                          {"--sensor-height", "1e-300", kOk},
                          {"--sensor-height", "1e300", kOk},
                          {"--sensor-height", "0", kUsage, "sensor height"},
                          {"--sensor-height", "nan", kUsage, "sensor height"},
                          {"--sensor-height", "inf", kUsage, "sensor height"},
                          {"--noise", "0", kOk},
                          {"--noise", "1e300", kOk},
                          {"--noise", "-1", kUsage, "noise"},
                          {"--noise", "nan", kUsage, "noise"},
                          {"--noise", "inf", kUsage, "noise"},
                          {"--max-range", "1e300", kOk},
                          {"--max-range", "1.01", kOk},
                          {"--max-range", "1", kUsage, "max range"},  // = min range
                          {"--max-range", "0", kUsage, "max range"},
                          {"--max-range", "nan", kUsage, "max range"},
                          {"--max-range", "inf", kUsage, "max range"},
                          {"--min-range", "0", kOk},
                          {"--min-range", "79.9", kOk},
                          {"--min-range", "80", kUsage, "range"},
                          {"--min-range", "-1", kUsage, "min range"},
                          {"--min-range", "nan", kUsage, "min range"},
                          {"--dropout", "0", kOk},
                          {"--dropout", "0.999", kOk},
                          {"--dropout", "1", kUsage, "dropout"},
                          {"--dropout", "-0.1", kUsage, "dropout"},
                          {"--dropout", "nan", kUsage, "dropout"},
                          {"--sensor", "1e6,1e6,0", kOk},
                          {"--sensor", "1e300,0,0", kOk},
                          {"--sensor", "nan,0,0", kUsage, "--sensor"},
                          {"--extent", "3.01", kOk},  // just beyond the 3 m clear radius
                          {"--extent", "1e300", kOk},
                          {"--extent", "3", kUsage, "extent"},
                          {"--extent", "nan", kUsage, "extent"},
                          {"--extent", "inf", kUsage, "extent"},
                          {"--walls", "0", kOk},
                          {"--walls", "-1", kUsage, "walls"},
                          {"--walls", "1001", kUsage, "walls"},
                          {"--walls", "1000000000", kUsage, "walls"},
                          {"--boxes", "0", kOk},
                          {"--boxes", "1000", kOk},  // the disc fills up: the rest find no spot
                          {"--boxes", "-1", kUsage, "boxes"},
                          {"--boxes", "1001", kUsage, "boxes"},
                          {"--poles", "0", kOk},
                          {"--poles", "-1", kUsage, "poles"},
                          {"--poles", "100000", kUsage, "poles"},
                          {"--people", "0", kOk},
                          {"--people", "-1", kUsage, "people"},
                          {"--people", "100000", kUsage, "people"}}));
}

TEST(Params, SynthBin) {
  const std::string base = "synth bin -o {out}/b.ply --labels {out}/b.labels --poses {out}/p.json";
  run_table(base + " --width 120 --height 90 -q", {{"--parts", "1", kOk},
                                                   {"--parts", "14", kOk},
                                                   {"--parts", "0", kUsage, "parts"},
                                                   {"--parts", "-1", kUsage, "parts"}});
  run_table(base + " --parts 2 --height 8 -q", {{"--width", "8", kOk},
                                                {"--width", "8192", kOk},
                                                {"--width", "8193", kUsage, "image size"},
                                                {"--width", "7", kUsage, "image size"},
                                                {"--width", "-1", kUsage, "image size"}});
  run_table(base + " --parts 2 --width 8 -q", {{"--height", "8", kOk},
                                               {"--height", "8192", kOk},
                                               {"--height", "7", kUsage, "image size"},
                                               {"--height", "0", kUsage, "image size"}});
  run_table(base + " --width 120 --height 90 --parts 2 -q",
            with_threads({{"--camera-height", "0.5", kOk},  // = the default noise
                          {"--camera-height", "0.49", kUsage, "camera height"},  // below the noise
                          {"--camera-height", "1e-300", kUsage, "camera height"},
                          {"--camera-height", "1e300", kOk},
                          {"--camera-height", "0", kUsage, "camera height"},
                          {"--camera-height", "nan", kUsage, "camera height"},
                          {"--camera-height", "inf", kUsage, "camera height"},
                          {"--fov", "1e-300", kOk},
                          {"--fov", "169.9", kOk},
                          {"--fov", "170", kUsage, "fov"},
                          {"--fov", "0", kUsage, "fov"},
                          {"--fov", "nan", kUsage, "fov"},
                          {"--noise", "0", kOk},
                          {"--noise", "700", kOk},  // = the camera height
                          {"--noise", "700.1", kUsage, "depth noise"},
                          {"--noise", "1e300", kUsage, "depth noise"},
                          {"--noise", "-1", kUsage, "noise"},
                          {"--noise", "nan", kUsage, "noise"},
                          {"--noise", "inf", kUsage, "noise"},
                          {"--adhesion", "0", kOk},
                          {"--adhesion", "10", kOk},
                          {"--adhesion", "10.1", kUsage, "adhesion"},
                          {"--adhesion", "-1", kUsage, "adhesion"},
                          {"--adhesion", "nan", kUsage, "adhesion"},
                          {"--flying-pixels", "0", kOk},
                          {"--flying-pixels", "1", kOk},
                          {"--flying-pixels", "1.1", kUsage, "flying"},
                          {"--flying-pixels", "nan", kUsage, "flying"},
                          {"--density", "1e-300", kOk},
                          {"--density", "10", kOk},
                          {"--density", "10.1", kUsage, "density"},
                          {"--density", "0", kUsage, "density"},
                          {"--density", "nan", kUsage, "density"},
                          {"--seed", "0", kOk},
                          {"--seed", "18446744073709551615", kOk},
                          {"--seed", "1.5", kUsage, "--seed"},
                          {"--seed", "-1", kUsage, "--seed"},
                          {"--seed", "18446744073709551616", kUsage, "--seed"}}));
}

TEST(Params, Render) {
  const std::string in = q(mesh());
  run_table("render " + in + " -o {out}/r.png --supersample 1 --height 8 -q",
            {{"--width", "1", kOk},
             {"--width", "16384", kOk},
             {"--width", "16385", kUsage, "image size"},
             {"--width", "0", kUsage, "image size"},
             {"--width", "-1", kUsage, "image size"}});
  run_table("render " + in + " -o {out}/r.png --supersample 1 --width 8 -q",
            {{"--height", "1", kOk},
             {"--height", "16384", kOk},
             {"--height", "16385", kUsage, "image size"},
             {"--height", "0", kUsage, "image size"}});
  run_table("render " + in + " -o {out}/r.png --width 48 --height 32 --points " + q(lidar()) + " -q",
            {{"--fov", "1e-300", kOk},
             {"--fov", "169.9", kOk},
             {"--fov", "170", kUsage, "field of view"},
             {"--fov", "0", kUsage, "field of view"},
             {"--fov", "nan", kUsage, "field of view"},
             {"--point-size", "1", kOk},
             {"--point-size", "64", kOk},
             {"--point-size", "65", kUsage, "point size"},
             {"--point-size", "0", kUsage, "point size"},
             {"--color-by", "height", kOk},
             {"--color-by", "colour", kUsage, "colouring"},
             {"--lidar-view", "1e-300", kOk},
             {"--lidar-view", "0", kUsage, "LiDAR view"},
             {"--lidar-view", "nan", kUsage, "LiDAR view"},
             {"--lidar-min-extent", "1e300", kOk},
             {"--lidar-min-extent", "-1", kUsage, "LiDAR minimum extent"},
             {"--legend-entries", "256", kOk},
             {"--legend-entries", "257", kUsage, "legend entries"},
             {"--quality", "100", kOk},
             {"--quality", "0", kUsage, "--quality"},
             {"--point-color", "255,255,255", kOk},
             {"--point-color", "256,0,0", kUsage, "--point-color"},
             {"--point-color", "nan,0,0", kUsage, "--point-color"},
             {"--supersample", "1", kOk},
             {"--supersample", "4", kOk},
             {"--supersample", "0", kUsage, "supersample"},
             {"--supersample", "5", kUsage, "supersample"},
             {"--ambient", "0", kOk},
             {"--ambient", "1", kOk},
             {"--ambient", "1.1", kUsage, "ambient"},
             {"--ambient", "nan", kUsage, "ambient"},
             {"--eye", "1e300,0,0", kOk},
             {"--eye", "nan,0,0", kUsage, "--eye"},
             {"--up", "0,0,0", kUsage, "up"},
             {"--up", "nan,0,1", kUsage, "--up"}});
  run_table("render " + in + " -o {out}/r.png --width 48 --height 32 --ortho -q",
            {{"--ortho-height", "0", kOk},
             {"--ortho-height", "1e-300", kOk},
             {"--ortho-height", "1e300", kOk},
             {"--ortho-height", "-1", kUsage, "orthographic height"},
             {"--ortho-height", "nan", kUsage, "orthographic height"}});
}

TEST(Params, Segment) {
  const std::string in = q(bin().bin);
  run_table("segment " + in + " -o {out}/s.ply --labels {out}/s.labels --report {out}/r.json -q",
            with_threads({{"--voxel", "0", kOk},
                          {"--voxel", "2", kOk},
                          {"--voxel", "1000", kOk},  // one voxel larger than the pile
                          {"--voxel", "1e300", kOk},
                          {"--voxel", "1e-300", kUsage, "voxel"},
                          {"--voxel", "-1", kUsage, "voxel size"},
                          {"--voxel", "nan", kUsage, "voxel size"},
                          {"--voxel", "inf", kUsage, "voxel size"},
                          {"--seed", "1e300", kOk},
                          {"--seed", "1", kUsage, "seed size"},  // smaller than the automatic voxel
                          {"--seed", "-1", kUsage, "seed size"},
                          {"--seed", "nan", kUsage, "seed size"},
                          {"--plane-threshold", "1e-300", kOk},
                          {"--plane-threshold", "1e300", kOk},
                          {"--plane-threshold", "0", kUsage, "plane threshold"},
                          {"--plane-threshold", "nan", kUsage, "plane threshold"},
                          {"--merge-threshold", "1e-300", kOk},
                          {"--merge-threshold", "1e300", kOk},
                          {"--merge-threshold", "0", kUsage, "merge threshold"},
                          {"--merge-threshold", "inf", kUsage, "merge threshold"},
                          {"--border-vote", "0", kOk},
                          {"--border-vote", "1", kOk},
                          {"--border-vote", "1.5", kUsage, "border vote"},
                          {"--border-vote", "-0.1", kUsage, "border vote"},
                          {"--border-vote", "nan", kUsage, "border vote"}}));
  run_table("segment " + in + " -o {out}/s.ply --voxel 4 -q",
            {{"--seed", "4", kOk}, {"--seed", "3.99", kUsage, "seed"}});
}

TEST(Params, Eval) {
  const Inputs& in = bin();
  run_table("eval --json --gt " + q(in.bin_labels) + " --pred " + q(in.pred_labels),
            {{"--background-below", "-2147483648", kOk},
             {"--background-below", "2147483647", kOk},  // no instance at all
             {"--background-below", "2147483648", kUsage, "--background-below"},
             {"--precision-threshold", "1", kOk},
             {"--precision-threshold", "1e-300", kOk},
             {"--precision-threshold", "0", kUsage, "precision threshold"},
             {"--precision-threshold", "1.1", kUsage, "precision threshold"},
             {"--precision-threshold", "nan", kUsage, "precision threshold"},
             {"--recall-threshold", "0", kOk},
             {"--recall-threshold", "0.999", kOk},
             {"--recall-threshold", "1", kUsage, "recall threshold"},
             {"--recall-threshold", "nan", kUsage, "recall threshold"}},
            /*json_stdout=*/true);
}

TEST(Params, Register) {
  const std::string bunny = q(test::data_path("registration/bun0.pcd"));
  run_table("register " + bunny + " " + bunny + " -o {out}/p.txt --report {out}/r.json -q",
            with_threads({{"--voxel", "0", kOk},
                          {"--voxel", "1000", kNoResult, "no pose"},  // one voxel
                          {"--voxel", "1e-300", kUsage, "voxel"},
                          {"--voxel", "-1", kUsage, "voxel_size"},
                          {"--voxel", "nan", kUsage, "voxel_size"},
                          {"--voxel", "inf", kUsage, "voxel_size"},
                          {"--auto-voxel-points", "1000000000", kOk},
                          {"--auto-voxel-points", "99", kUsage, "auto_voxel_points"},
                          {"--auto-voxel-points", "-1", kUsage, "--auto-voxel-points"},
                          {"--normal-radius", "1e-300", kOk},
                          {"--normal-radius", "1e300", kOk},
                          {"--normal-radius", "-1", kUsage, "normal_radius"},
                          {"--normal-radius", "nan", kUsage, "normal_radius"},
                          {"--feature-radius", "1e-300", kNoResult, "no pose"},  // no descriptor
                          {"--feature-radius", "-1", kUsage, "feature_radius"},
                          {"--feature-radius", "inf", kUsage, "feature_radius"},
                          {"--max-distance", "1e300", kOk},
                          {"--max-distance", "1e-300", kUsage, "correspondence distance"},  // finer than the search grid
                          {"--max-distance", "-1", kUsage, "max_correspondence_distance"},
                          {"--max-distance", "nan", kUsage, "max_correspondence_distance"},
                          {"--icp-voxel", "1e300", kNoResult, "no pose"},  // one point per cloud
                          {"--icp-voxel", "1e-300", kUsage, "voxel"},
                          {"--icp-voxel", "-1", kUsage, "icp_voxel_size"},
                          {"--iterations", "100000000", kOk},
                          {"--iterations", "0", kUsage, "max_iterations"},
                          {"--iterations", "-1", kUsage, "max_iterations"},
                          {"--similarity", "0", kOk},
                          {"--similarity", "0.99", kOk},
                          {"--similarity", "1", kUsage, "edge_similarity"},
                          {"--similarity", "nan", kUsage, "edge_similarity"},
                          {"--icp-iterations", "1", kOk},
                          {"--icp-iterations", "100000000", kOk},
                          {"--icp-iterations", "0", kUsage, "max_iterations"},
                          {"--seed", "0", kOk},
                          {"--seed", "18446744073709551615", kOk},
                          {"--seed", "-1", kUsage, "--seed"},
                          {"--source-viewpoint", "1e300,0,0", kOk},
                          {"--source-viewpoint", "nan,0,0", kUsage, "--source-viewpoint"}}));
}

TEST(Params, Localize) {
  const Inputs& in = bin();
  const std::string base = "localize " + q(in.bin) + " --labels " + q(in.bin_labels) + " --template " + q(in.tee) +
                           " -o {out}/p.json -q";
  run_table(base + " --iterations 200", {{"--mesh-samples", "1000", kOk},
                                         {"--mesh-samples", "2", kUsage, "at least 3"},
                                         {"--mesh-samples", "0", kUsage, "--mesh-samples"},
                                         {"--mesh-samples", "-1", kUsage, "--mesh-samples"},
                                         {"--mesh-samples", "1000000000", kUsage, "--mesh-samples"}});
  run_table(base + " --mesh-samples 5000",
            {{"--iterations", "1", kOk}, {"--iterations", "0", kUsage, "max_iterations"}});
  run_table(base + " --mesh-samples 5000 --iterations 200",
            with_threads({{"--voxel", "0", kOk},
                          {"--voxel", "1000", kOk},
                          {"--voxel", "1e300", kOk},
                          {"--voxel", "1e-300", kUsage, "voxel"},
                          {"--voxel", "nan", kUsage, "voxel_size"},
                          {"--normal-radius", "1e-300", kOk},
                          {"--normal-radius", "-1", kUsage, "normal_radius"},
                          {"--feature-radius", "1e-300", kOk},
                          {"--feature-radius", "inf", kUsage, "feature_radius"},
                          {"--max-distance", "1e-300", kUsage, "correspondence distance"},
                          {"--max-distance", "1e300", kOk},
                          {"--max-distance", "-1", kUsage, "max_correspondence_distance"},
                          {"--icp-iterations", "1", kOk},
                          {"--icp-iterations", "0", kUsage, "max_iterations"},
                          {"--high-match-mse", "1e-300", kOk},
                          {"--high-match-mse", "0", kUsage, "high_match_mse"},
                          {"--high-match-mse", "1e300", kOk},
                          {"--high-match-mse", "-1", kUsage, "high"},
                          {"--high-match-mse", "nan", kUsage, "high"},
                          {"--min-points", "3", kOk},
                          {"--min-points", "1000000000", kOk},  // no segment registered
                          {"--min-points", "2", kUsage, "min"},
                          {"--min-points", "-1", kUsage, "--min-points"},
                          {"--seed", "0", kOk},
                          {"--seed", "18446744073709551615", kOk},
                          {"--viewpoint", "nan,0,0", kUsage, "--viewpoint"}}));
}

// ------------------------------------------------------------ to_json()

// One field of a Params struct: its name and a change of its default value.
template <class P>
struct Field {
  const char* name;
  std::function<void(P&)> change;
};
#define SVKIT_FIELD(name, ...) {#name, [](auto& p) { __VA_ARGS__; }}

// The fields listed are exactly the keys of to_json() (a field left out of
// to_json() fails the count or the lookup), and each one, changed alone,
// changes its own key and no other.
template <class P>
void expect_json_fields(const std::vector<Field<P>>& fields) {
  const nlohmann::json base = nlohmann::json::parse(P{}.to_json());
  ASSERT_TRUE(base.is_object());
  EXPECT_EQ(base.size(), fields.size()) << base.dump();
  for (const Field<P>& f : fields) {
    ASSERT_TRUE(base.contains(f.name)) << f.name << " missing from " << base.dump();
    P p{};
    f.change(p);
    nlohmann::json changed = nlohmann::json::parse(p.to_json());
    EXPECT_NE(changed[f.name], base[f.name]) << f.name;
    changed.erase(f.name);
    nlohmann::json rest = base;
    rest.erase(f.name);
    EXPECT_EQ(changed, rest) << f.name << " changed other keys";
  }
}

TEST(ParamsJson, Core) {
  expect_json_fields<VoxelGridParams>({SVKIT_FIELD(voxel_size, p.voxel_size *= 2)});
  expect_json_fields<NormalParams>({SVKIT_FIELD(k, ++p.k), SVKIT_FIELD(radius, p.radius += 1),
                                    SVKIT_FIELD(viewpoint, p.viewpoint.y() = 1),
                                    SVKIT_FIELD(method, p.method = NormalMethod::Jet)});
  expect_json_fields<StatisticalOutlierParams>({SVKIT_FIELD(k, ++p.k), SVKIT_FIELD(std_mul, p.std_mul += 1)});
  expect_json_fields<RadiusOutlierParams>(
      {SVKIT_FIELD(radius, p.radius += 1), SVKIT_FIELD(min_neighbors, ++p.min_neighbors)});
  expect_json_fields<PlaneParams>(
      {SVKIT_FIELD(distance_threshold, p.distance_threshold *= 2), SVKIT_FIELD(max_iterations, ++p.max_iterations),
       SVKIT_FIELD(confidence, p.confidence = 0.5), SVKIT_FIELD(min_inlier_fraction, p.min_inlier_fraction = 0.5),
       SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(refine, p.refine = !p.refine)});
  expect_json_fields<CoverageParams>({SVKIT_FIELD(threshold, p.threshold *= 2),
                                      SVKIT_FIELD(band_width, p.band_width *= 2),
                                      SVKIT_FIELD(max_range, p.max_range += 1),
                                      SVKIT_FIELD(min_range, p.min_range += 1),
                                      SVKIT_FIELD(sensor, p.sensor.z() = 1)});
  expect_json_fields<MeshQualityParams>(
      {SVKIT_FIELD(coverage, p.coverage.threshold *= 2), SVKIT_FIELD(aspect_limit, p.aspect_limit *= 2)});
  expect_json_fields<SurfaceSampleParams>({SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(samples, ++p.samples),
                                           SVKIT_FIELD(center, p.center.x() = 1),
                                           SVKIT_FIELD(radius, p.radius += 1)});
  expect_json_fields<PipelineParams>(
      {SVKIT_FIELD(max_in_flight, ++p.max_in_flight), SVKIT_FIELD(threads, ++p.threads)});
}

TEST(ParamsJson, Lidar) {
  expect_json_fields<SeedParams>(
      {SVKIT_FIELD(seed_size, p.seed_size *= 2), SVKIT_FIELD(min_fraction, p.min_fraction *= 2),
       SVKIT_FIELD(min_voxels, ++p.min_voxels), SVKIT_FIELD(range_window, ++p.range_window),
       SVKIT_FIELD(seed_levels, ++p.seed_levels), SVKIT_FIELD(split_fill, p.split_fill *= 2)});
  expect_json_fields<GrowParams>(
      {SVKIT_FIELD(spatial_weight, p.spatial_weight *= 2), SVKIT_FIELD(normal_weight, p.normal_weight *= 2),
       SVKIT_FIELD(reach_factor, p.reach_factor *= 2), SVKIT_FIELD(k_initial, ++p.k_initial),
       SVKIT_FIELD(k_step, ++p.k_step), SVKIT_FIELD(k_max, ++p.k_max), SVKIT_FIELD(max_expansions, ++p.max_expansions)});
  expect_json_fields<AdjacencyParams>({SVKIT_FIELD(reliable_factor, p.reliable_factor *= 2),
                                       SVKIT_FIELD(max_gap_slope_deg, p.max_gap_slope_deg = 45),
                                       SVKIT_FIELD(max_distance, p.max_distance = 3)});
  expect_json_fields<SurfaceParams>(
      {SVKIT_FIELD(projection, p.projection = Projection::Xy), SVKIT_FIELD(max_edge, p.max_edge *= 2),
       SVKIT_FIELD(split_nonmanifold_vertices, p.split_nonmanifold_vertices = !p.split_nonmanifold_vertices),
       SVKIT_FIELD(max_normal_deviation_deg, p.max_normal_deviation_deg = 10),
       SVKIT_FIELD(plane_tolerance, p.plane_tolerance += 1),
       SVKIT_FIELD(plane_slope_deg, p.plane_slope_deg = 30),
       SVKIT_FIELD(scan_line_gap_deg, p.scan_line_gap_deg = 1), SVKIT_FIELD(flip_aspect_ratio, p.flip_aspect_ratio = 5),
       SVKIT_FIELD(max_aspect_ratio, p.max_aspect_ratio = 20)});
  expect_json_fields<SharpParams>({SVKIT_FIELD(threshold, p.threshold = 0.5), SVKIT_FIELD(min_voxels, ++p.min_voxels)});
  expect_json_fields<LidarMeshParams>(
      {SVKIT_FIELD(sensor, p.sensor.x() = 1), SVKIT_FIELD(min_range, p.min_range *= 2),
       SVKIT_FIELD(voxel_size, p.voxel_size *= 2), SVKIT_FIELD(normal_k, ++p.normal_k),
       SVKIT_FIELD(seeds, p.seeds.seed_size *= 2), SVKIT_FIELD(growth, ++p.growth.k_max),
       SVKIT_FIELD(adjacency, p.adjacency.reliable_factor *= 2), SVKIT_FIELD(surface, p.surface.max_edge *= 2),
       SVKIT_FIELD(sharp, p.sharp.threshold = 0.5), SVKIT_FIELD(ground, p.ground.max_step *= 2)});
  expect_json_fields<GroundParams>(
      {SVKIT_FIELD(max_slope_deg, p.max_slope_deg *= 2), SVKIT_FIELD(max_step, p.max_step *= 2),
       SVKIT_FIELD(obstacle_height, p.obstacle_height *= 2), SVKIT_FIELD(ground_band, p.ground_band /= 2),
       SVKIT_FIELD(sensor_height, p.sensor_height += 1), SVKIT_FIELD(seed_radius, p.seed_radius *= 2),
       SVKIT_FIELD(max_ground_gap, p.max_ground_gap *= 2)});
}

TEST(ParamsJson, Segment) {
  expect_json_fields<VccsParams>(
      {SVKIT_FIELD(density_divisor, p.density_divisor *= 2),
       SVKIT_FIELD(spatial_weight, p.spatial_weight *= 2), SVKIT_FIELD(normal_weight, p.normal_weight *= 2),
       SVKIT_FIELD(reach_factor, p.reach_factor *= 2), SVKIT_FIELD(max_iterations, ++p.max_iterations),
       SVKIT_FIELD(centre_tolerance, p.centre_tolerance *= 2)});
  expect_json_fields<MlsParams>(
      {SVKIT_FIELD(enabled, p.enabled = !p.enabled), SVKIT_FIELD(radius_factor, p.radius_factor *= 2),
       SVKIT_FIELD(min_neighbors, ++p.min_neighbors), SVKIT_FIELD(bandwidth_factor, p.bandwidth_factor *= 2),
       SVKIT_FIELD(residual_sigma, p.residual_sigma *= 2), SVKIT_FIELD(residual_floor, p.residual_floor *= 2),
       SVKIT_FIELD(robust_iterations, ++p.robust_iterations), SVKIT_FIELD(member_sigma, p.member_sigma *= 2),
       SVKIT_FIELD(member_radius_outliers, p.member_radius_outliers = !p.member_radius_outliers),
       SVKIT_FIELD(min_fit_points, ++p.min_fit_points), SVKIT_FIELD(member_floor, p.member_floor *= 2)});
  expect_json_fields<MergeParams>(
      {SVKIT_FIELD(method, p.method = MergeMethod::Lccp), SVKIT_FIELD(threshold, p.threshold *= 2),
       SVKIT_FIELD(convex_passes, p.convex_passes = !p.convex_passes),
       SVKIT_FIELD(border_vote, p.border_vote = 0.5),
       SVKIT_FIELD(concavity_tolerance_deg, p.concavity_tolerance_deg *= 2),
       SVKIT_FIELD(sanity_criterion, p.sanity_criterion = !p.sanity_criterion)});
  expect_json_fields<BridgeParams>(
      {SVKIT_FIELD(enabled, p.enabled = !p.enabled), SVKIT_FIELD(junctions, p.junctions = !p.junctions),
       SVKIT_FIELD(min_nodes, ++p.min_nodes), SVKIT_FIELD(max_fit_rms, p.max_fit_rms *= 2),
       SVKIT_FIELD(max_union_rms_ratio, p.max_union_rms_ratio *= 2), SVKIT_FIELD(min_radial, p.min_radial /= 2),
       SVKIT_FIELD(max_axis_angle_deg, p.max_axis_angle_deg *= 2),
       SVKIT_FIELD(max_junction_angle_deg, p.max_junction_angle_deg *= 2),
       SVKIT_FIELD(max_radius_ratio, p.max_radius_ratio *= 2), SVKIT_FIELD(min_radius, p.min_radius *= 2),
       SVKIT_FIELD(max_radius, p.max_radius *= 2), SVKIT_FIELD(max_gap, p.max_gap *= 2),
       SVKIT_FIELD(min_occluded, p.min_occluded /= 2), SVKIT_FIELD(max_conflict, p.max_conflict *= 2)});
  expect_json_fields<SegmentParams>(
      {SVKIT_FIELD(method, p.method = SegmentMethod::Euclidean), SVKIT_FIELD(voxel_size, p.voxel_size += 1),
       SVKIT_FIELD(seed_size, p.seed_size += 1),
       SVKIT_FIELD(plane_threshold, p.plane_threshold *= 2), SVKIT_FIELD(plane_iterations, ++p.plane_iterations),
       SVKIT_FIELD(plane_min_fraction, p.plane_min_fraction *= 2), SVKIT_FIELD(plane_seed, ++p.plane_seed),
       SVKIT_FIELD(outlier_k, ++p.outlier_k), SVKIT_FIELD(outlier_std_mul, p.outlier_std_mul *= 2),
       SVKIT_FIELD(normal_k, ++p.normal_k), SVKIT_FIELD(normal_radius, p.normal_radius *= 2),
       SVKIT_FIELD(viewpoint, p.viewpoint.x() = 1), SVKIT_FIELD(rejoin, p.rejoin = !p.rejoin),
       SVKIT_FIELD(vccs, p.vccs.max_iterations += 1), SVKIT_FIELD(mls, p.mls.enabled = !p.mls.enabled),
       SVKIT_FIELD(merge, p.merge.method = MergeMethod::Lccp), SVKIT_FIELD(bridge, p.bridge.max_gap *= 2)});
  expect_json_fields<SegmentationScoreParams>({SVKIT_FIELD(background_below, ++p.background_below),
                                               SVKIT_FIELD(precision_threshold, p.precision_threshold = 0.5),
                                               SVKIT_FIELD(recall_threshold, p.recall_threshold = 0.25)});
}

TEST(ParamsJson, Registration) {
  expect_json_fields<FpfhParams>({SVKIT_FIELD(radius, p.radius *= 2)});
  expect_json_fields<PrepareParams>(
      {SVKIT_FIELD(voxel_size, p.voxel_size *= 2), SVKIT_FIELD(normal_radius, p.normal_radius *= 2),
       SVKIT_FIELD(normal_k, ++p.normal_k), SVKIT_FIELD(feature_radius, p.feature_radius *= 2),
       SVKIT_FIELD(keypoint_spacing, p.keypoint_spacing += 1), SVKIT_FIELD(viewpoint, p.viewpoint.x() = 1),
       SVKIT_FIELD(outward_normals, p.outward_normals = !p.outward_normals),
       SVKIT_FIELD(use_input_normals, p.use_input_normals = !p.use_input_normals),
       SVKIT_FIELD(build_feature_index, p.build_feature_index = !p.build_feature_index),
       SVKIT_FIELD(nearest_distance, p.nearest_distance += 1)});
  expect_json_fields<SacIaParams>(
      {SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(samples, ++p.samples),
       SVKIT_FIELD(correspondence_k, ++p.correspondence_k),
       SVKIT_FIELD(min_sample_distance, p.min_sample_distance += 1),
       SVKIT_FIELD(loss, p.loss = RobustLoss::Huber), SVKIT_FIELD(max_iterations, ++p.max_iterations),
       SVKIT_FIELD(edge_similarity, p.edge_similarity /= 2),
       SVKIT_FIELD(stop_inlier_fraction, p.stop_inlier_fraction /= 2),
       SVKIT_FIELD(max_score_points, ++p.max_score_points), SVKIT_FIELD(candidates, ++p.candidates)});
  expect_json_fields<IcpParams>({SVKIT_FIELD(method, p.method = IcpMethod::PointToPoint),
                                 SVKIT_FIELD(max_iterations, ++p.max_iterations),
                                 SVKIT_FIELD(relative_tolerance, p.relative_tolerance *= 2),
                                 SVKIT_FIELD(kernel, p.kernel = RobustKernel::Tukey),
                                 SVKIT_FIELD(kernel_scale, p.kernel_scale += 1)});
  expect_json_fields<RegistrationParams>(
      {SVKIT_FIELD(voxel_size, p.voxel_size += 1), SVKIT_FIELD(auto_voxel_points, ++p.auto_voxel_points),
       SVKIT_FIELD(normal_radius, p.normal_radius += 1), SVKIT_FIELD(feature_radius, p.feature_radius += 1),
       SVKIT_FIELD(keypoint_spacing, p.keypoint_spacing += 1),
       SVKIT_FIELD(max_correspondence_distance, p.max_correspondence_distance += 1),
       SVKIT_FIELD(icp_voxel_size, p.icp_voxel_size += 1), SVKIT_FIELD(fine_scales, ++p.fine_scales),
       SVKIT_FIELD(fine_voxel_size, p.fine_voxel_size += 1), SVKIT_FIELD(fine_voxel_points, ++p.fine_voxel_points),
       SVKIT_FIELD(fine_kernel, p.fine_kernel = RobustKernel::Huber),
       SVKIT_FIELD(fine_kernel_scale, p.fine_kernel_scale *= 2), SVKIT_FIELD(fine_iterations, ++p.fine_iterations),
       SVKIT_FIELD(min_range, p.min_range += 1), SVKIT_FIELD(source_viewpoint, p.source_viewpoint.x() = 1),
       SVKIT_FIELD(target_viewpoint, p.target_viewpoint.x() = 1), SVKIT_FIELD(icp_only, p.icp_only = !p.icp_only),
       SVKIT_FIELD(initial, p.initial(0, 3) = 1), SVKIT_FIELD(sac_ia, ++p.sac_ia.seed),
       SVKIT_FIELD(icp, ++p.icp.max_iterations)});
  expect_json_fields<LocalizeParams>(
      {SVKIT_FIELD(registration, p.registration.icp_only = true), SVKIT_FIELD(viewpoint, p.viewpoint.x() = 1),
       SVKIT_FIELD(segment_normals, p.segment_normals = SegmentNormals::Outward),
       SVKIT_FIELD(high_match_mse, p.high_match_mse *= 2), SVKIT_FIELD(min_points, ++p.min_points)});
}

TEST(ParamsJson, RenderSynthCapture) {
  expect_json_fields<RenderParams>(
      {SVKIT_FIELD(width, ++p.width), SVKIT_FIELD(height, ++p.height),
       SVKIT_FIELD(eye, p.eye = Eigen::Vector3d(1, 2, 3)), SVKIT_FIELD(target, p.target = Eigen::Vector3d::Zero()),
       SVKIT_FIELD(up, p.up = Eigen::Vector3d::UnitY()), SVKIT_FIELD(fov_deg, p.fov_deg *= 2),
       SVKIT_FIELD(orthographic, p.orthographic = !p.orthographic), SVKIT_FIELD(ortho_height, p.ortho_height += 1),
       SVKIT_FIELD(background, p.background.r = 0), SVKIT_FIELD(mesh_color, p.mesh_color.g = 0),
       SVKIT_FIELD(ambient, p.ambient /= 2), SVKIT_FIELD(light, p.light.z() = 1),
       SVKIT_FIELD(wireframe, p.wireframe = !p.wireframe), SVKIT_FIELD(wire_color, p.wire_color.b = 0),
       SVKIT_FIELD(wire_width_px, p.wire_width_px *= 2), SVKIT_FIELD(point_color, p.point_color.r = 0),
       SVKIT_FIELD(point_size_px, ++p.point_size_px), SVKIT_FIELD(supersample, ++p.supersample),
       SVKIT_FIELD(sensor, p.sensor = Eigen::Vector3d(1, 0, 0)), SVKIT_FIELD(lidar_min_extent, p.lidar_min_extent *= 2),
       SVKIT_FIELD(lidar_view, p.lidar_view *= 2), SVKIT_FIELD(nearest_vertex_color, p.nearest_vertex_color = true),
       SVKIT_FIELD(point_depth_bias, p.point_depth_bias = -0.01)});
  expect_json_fields<ColorParams>(
      {SVKIT_FIELD(by, p.by = ColorBy::Supervoxel), SVKIT_FIELD(legend_entries, ++p.legend_entries),
       SVKIT_FIELD(clip_share, p.clip_share *= 2), SVKIT_FIELD(none_color, p.none_color.r = 0)});
  expect_json_fields<SynthSceneParams>(
      {SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(sensor_height, p.sensor_height *= 2),
       SVKIT_FIELD(extent, p.extent *= 2), SVKIT_FIELD(clear_radius, p.clear_radius *= 2),
       SVKIT_FIELD(flat, p.flat = !p.flat), SVKIT_FIELD(walls, ++p.walls), SVKIT_FIELD(boxes, ++p.boxes),
       SVKIT_FIELD(poles, ++p.poles), SVKIT_FIELD(people, ++p.people)});
  expect_json_fields<SynthLidarParams>(
      {SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(sensor_position, p.sensor_position.z() = 2),
       SVKIT_FIELD(elevations_deg, p.elevations_deg = {-10.0, 10.0}), SVKIT_FIELD(azimuth_steps, ++p.azimuth_steps),
       SVKIT_FIELD(azimuth_offset_deg, p.azimuth_offset_deg += 1), SVKIT_FIELD(min_range, p.min_range *= 2),
       SVKIT_FIELD(max_range, p.max_range *= 2), SVKIT_FIELD(noise_sigma, p.noise_sigma *= 2),
       SVKIT_FIELD(dropout, p.dropout = 0.5)});
  expect_json_fields<SynthBinParams>(
      {SVKIT_FIELD(seed, ++p.seed), SVKIT_FIELD(part, p.part = BinPart::Elbow), SVKIT_FIELD(parts, ++p.parts),
       SVKIT_FIELD(camera_height, p.camera_height *= 2), SVKIT_FIELD(image_width, ++p.image_width),
       SVKIT_FIELD(image_height, ++p.image_height), SVKIT_FIELD(fov_deg, p.fov_deg /= 2),
       SVKIT_FIELD(depth_noise, p.depth_noise *= 2), SVKIT_FIELD(adhesion, p.adhesion *= 2),
       SVKIT_FIELD(flying_pixels, p.flying_pixels *= 2), SVKIT_FIELD(pile_density, p.pile_density *= 2)});
  expect_json_fields<PcapWriterOptions>(
      {SVKIT_FIELD(format, p.format = CaptureFormat::PcapNg), SVKIT_FIELD(big_endian, p.big_endian = !p.big_endian),
       SVKIT_FIELD(nanosecond, p.nanosecond = !p.nanosecond), SVKIT_FIELD(link_type, p.link_type = link_type::kRaw),
       SVKIT_FIELD(snap_length, --p.snap_length)});
  expect_json_fields<VelodyneCalibration>({SVKIT_FIELD(lasers, p.lasers.push_back(LaserCorrection{})),
                                           SVKIT_FIELD(distance_resolution, p.distance_resolution /= 2)});
  expect_json_fields<VelodyneFrameParams>(
      {SVKIT_FIELD(port, ++p.port), SVKIT_FIELD(model, p.model = VelodyneModel::Vlp16),
       SVKIT_FIELD(calibration, p.calibration.distance_resolution /= 2), SVKIT_FIELD(cut_angle_deg, p.cut_angle_deg += 1),
       SVKIT_FIELD(max_frame_packets, ++p.max_frame_packets)});
  expect_json_fields<VelodyneCaptureParams>(
      {SVKIT_FIELD(model, p.model = VelodyneModel::Vlp16), SVKIT_FIELD(pcap, p.pcap.nanosecond = true),
       SVKIT_FIELD(start_time, p.start_time += 1), SVKIT_FIELD(sensor, ++p.sensor.port),
       SVKIT_FIELD(host, p.host.ip[0] = 10), SVKIT_FIELD(position_every, ++p.position_every),
       SVKIT_FIELD(mode, p.mode = return_mode::kLast)});
}
#undef SVKIT_FIELD

// What the JSON holds: values that read back as the same double, nested params
// as objects, enums by name, vectors as arrays, and "inf" for an unbounded distance.
TEST(ParamsJson, ValuesReadBack) {
  VoxelGridParams v;
  v.voxel_size = 0.1 + 0.2;  // 0.30000000000000004: needs all 17 digits
  EXPECT_EQ(nlohmann::json::parse(v.to_json())["voxel_size"].get<double>(), v.voxel_size);

  const nlohmann::json seg = nlohmann::json::parse(SegmentParams{}.to_json());
  EXPECT_EQ(seg["merge"]["method"], "fused");
  EXPECT_EQ(seg["viewpoint"], nlohmann::json({0.0, 0.0, 0.0}));
  EXPECT_TRUE(seg["bridge"].is_object());

  EXPECT_EQ(nlohmann::json::parse(AdjacencyParams{}.to_json())["max_distance"], "inf");
  EXPECT_EQ(nlohmann::json::parse(RenderParams{}.to_json())["eye"], nullptr);
  const nlohmann::json reg = nlohmann::json::parse(RegistrationParams{}.to_json());
  EXPECT_EQ(reg["initial"][3], nlohmann::json({0.0, 0.0, 0.0, 1.0}));
  EXPECT_EQ(reg["icp"]["method"], "plane");
  const nlohmann::json cap = nlohmann::json::parse(VelodyneCaptureParams{}.to_json());
  EXPECT_EQ(cap["sensor"], nlohmann::json({{"ip", "192.168.1.201"}, {"port", 2368}}));
}

}  // namespace
}  // namespace svkit
