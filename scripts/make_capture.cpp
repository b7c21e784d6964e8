// Writes an HDL-32E capture (.pcap) from ordered frames: `frames` revolutions,
// cycling through the given frame files, encoded into data packets with
// svkit's writer (a position packet after every 100 data packets). Used by
// scripts/check_outputs.sh, which compiles it against a build of the
// library (no capture is shipped in data/), and to make the 100-frame
// capture of doc/mesh.md's stream figures.
//
//   make_capture OUT.pcap FRAMES FRAME.pcd [FRAME.pcd ...]
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "svkit/io.h"
#include "svkit/velodyne.h"

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: make_capture OUT.pcap FRAMES FRAME.pcd [FRAME.pcd ...]\n";
    return 1;
  }
  try {
    const int frames = std::stoi(argv[2]);
    const svkit::VelodyneCalibration cal = svkit::default_calibration(svkit::VelodyneModel::Hdl32e);
    std::vector<std::vector<svkit::VelodyneFiringData>> firings;
    for (int i = 3; i < argc; ++i) firings.push_back(svkit::firings_from_ordered_frame(svkit::read_point_cloud(argv[i]), cal));
    std::ofstream out(argv[1], std::ios::binary);
    svkit::VelodyneCaptureParams p;
    p.position_every = 100;
    svkit::VelodyneCaptureWriter w(out, p);
    for (int i = 0; i < frames; ++i)
      for (const auto& f : firings[static_cast<std::size_t>(i) % firings.size()]) w.add(f);
    w.finish();
    out.close();
    if (!out) throw std::runtime_error(std::string("cannot write ") + argv[1]);
  } catch (const std::exception& e) {
    std::cerr << "make_capture: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
