// Velodyne captures, on a 100-frame HDL-32E capture built from the
// two real frames of data/lidar (alternating, encoded into packets with
// svkit's writer: 18,084 data packets, 180 position packets, 10 s of sensor
// time, 23 MB; cut at 270 degrees it gives back exactly the 100 frames):
//   pcap_read_udp          PcapReader::next_udp over the capture in memory
//   velodyne_decode_memory VelodyneFrameReader: every frame decoded (points, rings,
//                          intensities), capture in memory
//   velodyne_decode_file   the same from the file on disk (page cache)
//   svkit_mesh_capture/T   `svkit mesh capture.pcap -o DIR --cut-angle 270
//                          --threads T -q`: the program, end to end (decode,
//                          mesh 100 frames in parallel, write 100 PLY files)
// Counters: packets_per_s and x_realtime (packets per second / the HDL-32E's
// 1,808 packets per second, per CPU second of the decoding thread) for
// decoding; frames_per_s (wall) and child_cpu_ms_per_frame (the program's
// user + system CPU time per frame, all threads) end to end.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/resource.h>
#include <unistd.h>

#include "svkit/io.h"
#include "svkit/pcap.h"
#include "svkit/velodyne.h"

namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 100;
// One HDL-32E data packet holds 12 firings of 46.08 us: 1,808.4 packets per second.
constexpr double kSensorPacketsPerSecond = 1.0 / (12 * 46.08e-6);

struct BenchCapture {
  std::string bytes;
  std::size_t packets = 0;
  fs::path dir, file;
  BenchCapture() {
    const svkit::PointCloud a = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
    const svkit::PointCloud b = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251371071.pcd");
    const svkit::VelodyneCalibration cal = svkit::default_calibration(svkit::VelodyneModel::Hdl32e);
    const auto fa = svkit::firings_from_ordered_frame(a, cal);
    const auto fb = svkit::firings_from_ordered_frame(b, cal);
    std::ostringstream out;
    {
      svkit::VelodyneCaptureParams p;
      p.position_every = 100;
      svkit::VelodyneCaptureWriter w(out, p);
      for (int i = 0; i < kFrames; ++i)
        for (const auto& f : i % 2 ? fb : fa) w.add(f);
      w.finish();
      packets = w.packets();
    }
    bytes = out.str();
    dir = fs::temp_directory_path() / ("svkit_bench_pcap_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    file = dir / "capture.pcap";
    std::ofstream(file, std::ios::binary) << bytes;
  }
  ~BenchCapture() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

const BenchCapture& capture() {
  static const BenchCapture c;
  return c;
}

std::span<const std::uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

void set_decode_counters(benchmark::State& state, std::size_t packets) {
  state.counters["packets_per_s"] =
      benchmark::Counter(static_cast<double>(packets * state.iterations()), benchmark::Counter::kIsRate);
  state.counters["x_realtime"] = benchmark::Counter(
      static_cast<double>(packets * state.iterations()) / kSensorPacketsPerSecond, benchmark::Counter::kIsRate);
  state.SetBytesProcessed(static_cast<std::int64_t>(capture().bytes.size() * state.iterations()));
}

void pcap_read_udp(benchmark::State& state) {
  const BenchCapture& c = capture();
  for (auto _ : state) {
    svkit::PcapReader r(bytes_of(c.bytes));
    svkit::UdpDatagram d;
    std::size_t n = 0;
    while (r.next_udp(d)) n += d.payload.size();
    benchmark::DoNotOptimize(n);
  }
  set_decode_counters(state, c.packets);
}

template <bool FromFile>
void velodyne_decode(benchmark::State& state) {
  const BenchCapture& c = capture();
  svkit::VelodyneFrameParams p;
  p.cut_angle_deg = 270.0;
  std::size_t frames = 0, points = 0;
  for (auto _ : state) {
    svkit::VelodyneFrameReader r = FromFile ? svkit::VelodyneFrameReader(c.file, p)
                                            : svkit::VelodyneFrameReader(bytes_of(c.bytes), p);
    svkit::VelodyneFrame f;
    frames = points = 0;
    while (r.next(f)) {
      ++frames;
      points += f.cloud.size();
      benchmark::DoNotOptimize(f.cloud.positions.data());
    }
  }
  if (frames != kFrames) state.SkipWithError("wrong frame count");
  set_decode_counters(state, c.packets);
  state.counters["frames"] = static_cast<double>(frames);
  state.counters["points"] = static_cast<double>(points);
}

void svkit_mesh_capture(benchmark::State& state) {
  const BenchCapture& c = capture();
  const fs::path out = c.dir / "meshes";
  const std::string cmd = std::string("'") + SVKIT_CLI + "' mesh '" + c.file.string() + "' -o '" + out.string() +
                          "' --cut-angle 270 -q --threads " + std::to_string(state.range(0));
  // The program's own CPU time (user + system of the child), which the
  // machine's load does not inflate the way it inflates wall time.
  const auto child_cpu = [] {
    rusage u{};
    ::getrusage(RUSAGE_CHILDREN, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  double cpu = 0.0;
  for (auto _ : state) {
    const double before = child_cpu();
    if (std::system(cmd.c_str()) != 0) {
      state.SkipWithError("svkit mesh failed");
      break;
    }
    cpu += child_cpu() - before;
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(kFrames * state.iterations()), benchmark::Counter::kIsRate);
  state.counters["child_cpu_ms_per_frame"] =
      1000.0 * cpu / static_cast<double>(kFrames * std::max<benchmark::IterationCount>(1, state.iterations()));
  std::error_code ec;
  fs::remove_all(out, ec);
}

}  // namespace

BENCHMARK(pcap_read_udp)->Unit(benchmark::kMillisecond);
BENCHMARK(velodyne_decode<false>)->Name("velodyne_decode_memory")->Unit(benchmark::kMillisecond);
BENCHMARK(velodyne_decode<true>)->Name("velodyne_decode_file")->Unit(benchmark::kMillisecond);
BENCHMARK(svkit_mesh_capture)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
