// Velodyne HDL-32E / VLP-16 packet decoding, frame splitting and encoding
// (velodyne.h). Packet layout (both models, 1206 bytes): 12 blocks of 100
// bytes {uint16 flag 0xEEFF, uint16 azimuth [0.01 deg], 32 x {uint16
// distance, uint8 intensity}}, uint32 timestamp [us past the hour], uint8
// return mode, uint8 product id; all little-endian.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <deque>
#include <numbers>
#include <optional>
#include <string>
#include <utility>

#include "core/json_internal.h"
#include "svkit/error.h"
#include "svkit/velodyne.h"

namespace svkit {
namespace {

// {"ip": "a.b.c.d", "port": n}.
detail::Json endpoint_json(const UdpEndpoint& e) {
  detail::Json j;
  j["ip"] = std::to_string(e.ip[0]) + "." + std::to_string(e.ip[1]) + "." + std::to_string(e.ip[2]) + "." +
            std::to_string(e.ip[3]);
  j["port"] = e.port;
  return j;
}


constexpr std::uint16_t kBlockFlag = 0xEEFF;
constexpr int kAzimuthUnits = 36000;
constexpr double kUnitToRad = std::numbers::pi / 18000.0;
constexpr double kDegToRad = std::numbers::pi / 180.0;
// VLP-16 timing (user manual): lasers 2.304 us apart, firings 55.296 us apart.
constexpr double kVlp16LaserUs = 2.304;
constexpr double kVlp16FiringUs = 55.296;
constexpr double kVlp16BlockUs = 2.0 * kVlp16FiringUs;
constexpr double kHdl32ePacketUs = 12 * 46.08;
constexpr double kVlp16PacketUs = 12 * kVlp16BlockUs;
// A VLP-16 block-to-block azimuth step above this is a gap (lost packet or
// corrupt azimuth), not the spin: 20 Hz gives 0.4 degree per block.
constexpr int kMaxBlockStep = 1000;

std::uint16_t le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | p[1] << 8); }
std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
void put16(std::uint8_t* p, std::uint16_t v) { p[0] = std::uint8_t(v), p[1] = std::uint8_t(v >> 8); }
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = std::uint8_t(v >> (8 * i));
}

// cos / sin of every azimuth unit, computed once.
struct AzimuthTable {
  std::vector<double> cos_, sin_;
  AzimuthTable() : cos_(kAzimuthUnits), sin_(kAzimuthUnits) {
    for (int i = 0; i < kAzimuthUnits; ++i) {
      cos_[static_cast<std::size_t>(i)] = std::cos(i * kUnitToRad);
      sin_[static_cast<std::size_t>(i)] = std::sin(i * kUnitToRad);
    }
  }
};
const AzimuthTable& azimuth_table() {
  static const AzimuthTable t;
  return t;
}

std::string hex2(unsigned v) {
  static const char* d = "0123456789abcdef";
  return std::string("0x") + d[(v >> 4) & 15] + d[v & 15];
}

std::string product_name(std::uint8_t id) {
  switch (id) {
    case 0x21: return "HDL-32E";
    case 0x22: return "VLP-16";
    case 0x24: return "Puck Hi-Res";
    case 0x28: return "VLP-32C";
    case 0x31: return "Velarray";
    case 0xA1: return "VLS-128";
    default: return "unknown product";
  }
}

}  // namespace

std::string_view to_string(VelodyneModel model) {
  switch (model) {
    case VelodyneModel::Auto: return "auto";
    case VelodyneModel::Hdl32e: return "hdl32e";
    case VelodyneModel::Vlp16: return "vlp16";
  }
  return "?";
}

VelodyneModel parse_velodyne_model(std::string_view name) {
  std::string s;
  for (char ch : name)
    if (ch != '-' && ch != '_') s += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (s == "auto") return VelodyneModel::Auto;
  if (s == "hdl32e" || s == "hdl32") return VelodyneModel::Hdl32e;
  if (s == "vlp16") return VelodyneModel::Vlp16;
  throw InvalidArgument("sensor model must be auto, hdl32e or vlp16, got '" + std::string(name) + "'");
}

int laser_count(VelodyneModel model) {
  return model == VelodyneModel::Hdl32e ? 32 : model == VelodyneModel::Vlp16 ? 16 : 0;
}

VelodyneModel model_from_product_id(std::uint8_t product_id) {
  if (product_id == 0x21) return VelodyneModel::Hdl32e;
  if (product_id == 0x22) return VelodyneModel::Vlp16;
  return VelodyneModel::Auto;
}

// ------------------------------------------------------------------ decoder

VelodyneDecoder::VelodyneDecoder(VelodyneModel model, VelodyneCalibration calibration)
    : model_(model), calibration_(std::move(calibration)) {
  if (model_ == VelodyneModel::Auto) throw InvalidArgument("VelodyneDecoder: the model must be hdl32e or vlp16");
  if (calibration_.lasers.empty()) {
    const double res = calibration_.distance_resolution;
    calibration_ = default_calibration(model_);
    calibration_.distance_resolution = res;
  }
  calibration_.validate();
  if (static_cast<int>(calibration_.size()) != laser_count(model_))
    throw InvalidArgument("calibration has " + std::to_string(calibration_.size()) + " lasers, the " +
                          std::string(to_string(model_)) + " has " + std::to_string(laser_count(model_)));
  const std::vector<std::uint16_t> rings = calibration_.rings();
  for (std::size_t i = 0; i < calibration_.size(); ++i) {
    const LaserCorrection& c = calibration_.lasers[i];
    Laser l{};
    l.cos_el = std::cos(c.elevation_deg * kDegToRad);
    l.sin_el = std::sin(c.elevation_deg * kDegToRad);
    l.cos_rot = std::cos(c.azimuth_offset_deg * kDegToRad);
    l.sin_rot = std::sin(c.azimuth_offset_deg * kDegToRad);
    l.dist_offset = c.distance_offset;
    l.vert_offset = c.vertical_offset;
    l.horiz_offset = c.horizontal_offset;
    l.time_fraction = model_ == VelodyneModel::Vlp16 ? static_cast<double>(i) * kVlp16LaserUs / kVlp16BlockUs : 0.0;
    l.ring = rings[i];
    if (c.azimuth_offset_deg != 0.0 || c.distance_offset != 0.0 || c.vertical_offset != 0.0 ||
        c.horizontal_offset != 0.0)
      plain_ = false;
    lasers_.push_back(l);
  }
  (void)azimuth_table();  // built before any thread decodes
}

bool VelodyneDecoder::decode(std::span<const std::uint8_t> payload, PointCloud& out, VelodynePacketInfo& info) const {
  info = VelodynePacketInfo{};
  if (payload.size() != kVelodynePacketSize) return false;
  const std::uint8_t* p = payload.data();
  info.sensor_time_us = le32(p + 1200);
  info.return_mode = p[1204];
  info.product_id = p[1205];
  const AzimuthTable& table = azimuth_table();
  const double res = calibration_.distance_resolution;

  std::array<int, kVelodyneBlocks> az{};
  std::array<bool, kVelodyneBlocks> valid{};
  std::size_t good = 0;
  for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
    const std::uint8_t* blk = p + 100 * b;
    az[b] = le16(blk + 2);
    valid[b] = le16(blk) == kBlockFlag && az[b] < kAzimuthUnits;
    good += valid[b];
  }
  info.bad_blocks = static_cast<std::uint32_t>(kVelodyneBlocks - good);
  if (good == 0) return false;

  // Growth is amortised by the vectors; one packet adds at most 384 points.
  const auto emit = [&](const Laser& l, std::uint16_t raw, std::uint8_t intensity, double c, double s) {
    double x, y, z;
    if (plain_) {
      const double r = raw * res;
      const double xy = r * l.cos_el;
      x = xy * c;
      y = -xy * s;
      z = r * l.sin_el;
    } else {
      // The ROS driver's correction: azimuth minus rot_correction, then the
      // vertical and horizontal offsets of the laser's origin.
      const double r = raw * res + l.dist_offset;
      const double cr = c * l.cos_rot + s * l.sin_rot, sr = s * l.cos_rot - c * l.sin_rot;
      const double xy = r * l.cos_el - l.vert_offset * l.sin_el;
      x = xy * cr + l.horiz_offset * sr;
      y = -(xy * sr - l.horiz_offset * cr);
      z = r * l.sin_el + l.vert_offset * l.cos_el;
    }
    out.positions.emplace_back(x, y, z);
    out.intensity.push_back(static_cast<float>(intensity));
    out.ring.push_back(l.ring);
  };

  if (model_ == VelodyneModel::Hdl32e) {
    for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
      if (!valid[b]) continue;
      const std::uint8_t* rec = p + 100 * b + 4;
      VelodyneFiring& f = info.firing[info.firings++];
      f.azimuth = static_cast<std::uint16_t>(az[b]);
      f.first_point = static_cast<std::uint32_t>(out.positions.size());
      const double c = table.cos_[static_cast<std::size_t>(az[b])], s = table.sin_[static_cast<std::size_t>(az[b])];
      for (std::size_t l = 0; l < 32; ++l, rec += 3) {
        const std::uint16_t raw = le16(rec);
        if (raw == 0) {
          ++info.zero_returns;
          continue;
        }
        emit(lasers_[l], raw, rec[2], c, s);
      }
      f.points = static_cast<std::uint32_t>(out.positions.size()) - f.first_point;
    }
    return true;
  }

  // VLP-16: the azimuth step of each block, to the next block with another
  // azimuth (dual return: two blocks per azimuth); gaps are filled from the
  // neighbouring blocks' steps.
  const std::size_t step = info.return_mode == return_mode::kDual ? 2 : 1;
  std::array<int, kVelodyneBlocks> gap{};
  gap.fill(-1);
  for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
    const std::size_t n = b + step;
    if (!valid[b] || n >= kVelodyneBlocks || !valid[n]) continue;
    const int g = (az[n] - az[b] + kAzimuthUnits) % kAzimuthUnits;
    if (g <= kMaxBlockStep) gap[b] = g;
  }
  int last = -1;
  for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
    if (gap[b] >= 0) last = gap[b];
    else if (last >= 0) gap[b] = last;
  }
  for (std::size_t b = kVelodyneBlocks; b-- > 0;) {
    if (gap[b] >= 0) last = gap[b];
    else gap[b] = last >= 0 ? last : 0;
  }
  for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
    if (!valid[b]) continue;
    const std::uint8_t* rec = p + 100 * b + 4;
    const double cb = table.cos_[static_cast<std::size_t>(az[b])], sb = table.sin_[static_cast<std::size_t>(az[b])];
    for (int seq = 0; seq < 2; ++seq) {
      VelodyneFiring& f = info.firing[info.firings++];
      f.azimuth = static_cast<std::uint16_t>((az[b] + static_cast<int>(std::lround(0.5 * seq * gap[b]))) % kAzimuthUnits);
      f.first_point = static_cast<std::uint32_t>(out.positions.size());
      for (std::size_t l = 0; l < 16; ++l, rec += 3) {
        const std::uint16_t raw = le16(rec);
        if (raw == 0) {
          ++info.zero_returns;
          continue;
        }
        const Laser& laser = lasers_[l];
        // Azimuth at the laser's firing time; the offset is small (< 1
        // degree), so cos/sin of it by series (error < 1e-15).
        const double d = gap[b] * (laser.time_fraction + 0.5 * seq) * kUnitToRad;
        const double d2 = d * d;
        const double cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
        const double sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
        emit(laser, raw, rec[2], cb * cd - sb * sd, sb * cd + cb * sd);
      }
      f.points = static_cast<std::uint32_t>(out.positions.size()) - f.first_point;
    }
  }
  return true;
}

// ------------------------------------------------------------------ frames

void VelodyneFrameParams::validate() const {
  if (!(cut_angle_deg >= 0.0 && cut_angle_deg < 360.0))
    throw InvalidArgument("cut angle must be in [0, 360) degrees, got " + std::to_string(cut_angle_deg));
  if (max_frame_packets < 1) throw InvalidArgument("max_frame_packets must be >= 1");
  if (!calibration.lasers.empty()) calibration.validate();
  if (model != VelodyneModel::Auto && !calibration.lasers.empty() &&
      static_cast<int>(calibration.size()) != laser_count(model))
    throw InvalidArgument("calibration has " + std::to_string(calibration.size()) + " lasers, the " +
                          std::string(to_string(model)) + " has " + std::to_string(laser_count(model)));
}

std::string VelodyneFrameParams::to_json() const {
  return detail::json_text({
      {"port", port}, {"model", std::string(to_string(model))},
      {"calibration", detail::json_object(calibration.to_json())}, {"cut_angle_deg", cut_angle_deg},
      {"max_frame_packets", max_frame_packets}});
}

namespace {
// Moves points [at, end) of `from` to a new cloud.
PointCloud split_tail(PointCloud& from, std::size_t at) {
  PointCloud tail;
  const auto off = static_cast<std::ptrdiff_t>(at);
  tail.positions.assign(from.positions.begin() + off, from.positions.end());
  tail.intensity.assign(from.intensity.begin() + off, from.intensity.end());
  tail.ring.assign(from.ring.begin() + off, from.ring.end());
  from.positions.resize(at);
  from.intensity.resize(at);
  from.ring.resize(at);
  return tail;
}
}  // namespace

struct VelodyneFrameReader::Impl {
  PcapReader pcap;
  VelodyneFrameParams params;
  VelodyneCaptureStats stats;
  std::optional<VelodyneDecoder> decoder;
  VelodyneFrame current;
  bool open = false;        // current holds firings
  bool started_at_cut = false;
  int first_rel = 0, prev_rel = 0;
  int cut = 0;
  std::size_t next_index = 0;
  std::deque<VelodyneFrame> ready;
  VelodynePacketInfo info;

  Impl(PcapReader r, const VelodyneFrameParams& p) : pcap(std::move(r)), params(p) {
    params.validate();
    cut = static_cast<int>(std::lround(params.cut_angle_deg * 100.0)) % kAzimuthUnits;
  }

  void bad(const UdpDatagram& d, const std::string& what) {
    if (stats.bad_packets++ == 0)
      stats.first_bad_packet = "packet " + std::to_string(d.index) + " (UDP to port " + std::to_string(d.dst_port) +
                               "): " + what;
  }

  std::size_t last_points = 0;  // of the previous frame: the next one's capacity

  void reserve(PointCloud& c) const {
    const std::size_t n = last_points + last_points / 8;
    c.positions.reserve(n);
    c.intensity.reserve(n);
    c.ring.reserve(n);
  }

  void close(bool ended_at_cut) {
    last_points = std::max(last_points, current.cloud.size());
    // A whole turn: began at the cut and ended at the next one (or, at the
    // end of the capture, within 1 degree before it).
    current.complete = started_at_cut && (ended_at_cut || prev_rel >= kAzimuthUnits - 100);
    current.azimuth_span_deg = std::max(0, prev_rel - first_rel) / 100.0;
    ready.push_back(std::move(current));
    current = VelodyneFrame{};
    open = false;
  }

  // Reads datagrams until one data packet was handled; false at the end.
  bool read_packet() {
    UdpDatagram d;
    while (pcap.next_udp(d)) {
      if (d.dst_port != params.port) {
        if (d.dst_port == kVelodynePositionPort) {
          ++stats.position_packets;
        } else {
          ++stats.other_udp;
          ++stats.other_ports[d.dst_port];
        }
        continue;
      }
      handle(d);
      return true;
    }
    return false;
  }

  void handle(const UdpDatagram& d) {
    if (d.payload.size() != kVelodynePacketSize) {
      bad(d, "UDP payload of " + std::to_string(d.payload.size()) + " bytes, a data packet has 1206");
      return;
    }
    const std::uint8_t product = d.payload[1205];
    if (!decoder) {
      VelodyneModel m = params.model;
      if (m == VelodyneModel::Auto) {
        m = model_from_product_id(product);
        if (m == VelodyneModel::Auto) {
          if (product != 0) {
            bad(d, "product id " + hex2(product) + " (" + product_name(product) +
                       ") is not a sensor svkit decodes (HDL-32E 0x21, VLP-16 0x22); force one with the model option");
            return;
          }
          // Older HDL-32E firmware leaves the factory bytes 0.
          m = params.calibration.size() == 16 ? VelodyneModel::Vlp16 : VelodyneModel::Hdl32e;
        }
      }
      decoder.emplace(m, params.calibration);
      stats.model = m;
      stats.product_id = product;
      stats.return_mode = d.payload[1204];
    } else if (params.model == VelodyneModel::Auto) {
      const VelodyneModel m = model_from_product_id(product);
      if (m != VelodyneModel::Auto && m != decoder->model()) {
        bad(d, "product id " + hex2(product) + " (" + product_name(product) + ") after packets of the " +
                   std::string(to_string(decoder->model())));
        return;
      }
    }
    if (!open) {
      current.cloud = PointCloud{};
      reserve(current.cloud);
    }
    if (!decoder->decode(d.payload, current.cloud, info)) {
      bad(d, "no block with the 0xEEFF flag and an azimuth below 36000");
      return;
    }
    ++stats.data_packets;
    stats.bad_blocks += info.bad_blocks;
    stats.zero_returns += info.zero_returns;
    std::size_t rebase = 0;  // points moved out of `current` by a split in this packet
    bool counted = false;
    for (std::uint32_t k = 0; k < info.firings; ++k) {
      const VelodyneFiring& f = info.firing[k];
      const int rel = (f.azimuth - cut + kAzimuthUnits) % kAzimuthUnits;
      if (open && prev_rel - rel > static_cast<int>(kWrapHysteresisDeg * 100.0)) {
        PointCloud tail = split_tail(current.cloud, f.first_point - rebase);
        rebase = f.first_point;
        close(true);
        current.cloud = std::move(tail);
        reserve(current.cloud);
        started_at_cut = true;
        counted = false;
      }
      if (!open) {
        open = true;
        current.index = next_index++;
        current.timestamp = d.timestamp;
        current.sensor_time_us = info.sensor_time_us;
        current.start_azimuth_deg = f.azimuth / 100.0;
        if (current.index == 0 || !started_at_cut) started_at_cut = rel < 100;
        first_rel = rel;
      }
      ++current.firings;
      prev_rel = rel;
      if (!counted) {
        ++current.packets;
        counted = true;
      }
      current.end_timestamp = d.timestamp;
    }
    if (open && current.packets >= params.max_frame_packets) {
      ++stats.forced_splits;
      close(false);
      started_at_cut = false;
    }
  }

  bool next(VelodyneFrame& frame) {
    while (ready.empty()) {
      if (!read_packet()) {
        if (open) close(false);
        break;
      }
    }
    if (ready.empty()) return false;
    frame = std::move(ready.front());
    ready.pop_front();
    ++stats.frames;
    stats.points += frame.cloud.size();
    return true;
  }
};

VelodyneFrameReader::VelodyneFrameReader(const std::filesystem::path& path, const VelodyneFrameParams& params)
    : impl_(std::make_unique<Impl>(PcapReader(path), params)) {}
VelodyneFrameReader::VelodyneFrameReader(std::istream& in, const VelodyneFrameParams& params, std::string name)
    : impl_(std::make_unique<Impl>(PcapReader(in, std::move(name)), params)) {}
VelodyneFrameReader::VelodyneFrameReader(std::span<const std::uint8_t> bytes, const VelodyneFrameParams& params,
                                         std::string name)
    : impl_(std::make_unique<Impl>(PcapReader(bytes, std::move(name)), params)) {}
VelodyneFrameReader::~VelodyneFrameReader() = default;
VelodyneFrameReader::VelodyneFrameReader(VelodyneFrameReader&&) noexcept = default;
VelodyneFrameReader& VelodyneFrameReader::operator=(VelodyneFrameReader&&) noexcept = default;

bool VelodyneFrameReader::next(VelodyneFrame& frame) { return impl_->next(frame); }
const VelodyneCaptureStats& VelodyneFrameReader::stats() const { return impl_->stats; }
const PcapReader& VelodyneFrameReader::pcap() const { return impl_->pcap; }

FrameSelection parse_frame_selection(std::string_view range, std::size_t every) {
  FrameSelection sel;
  if (every == 0) throw InvalidArgument("--every must be >= 1");
  sel.every = every;
  const auto number = [&](std::string_view t, std::size_t& v) {
    if (t.empty()) return false;
    std::size_t x = 0;
    for (char ch : t) {
      if (ch < '0' || ch > '9' || x > SIZE_MAX / 10 - 1) return false;
      x = x * 10 + static_cast<std::size_t>(ch - '0');
    }
    v = x;
    return true;
  };
  const auto bad = [&] {
    throw InvalidArgument("--frames: expected A:B (frames A to B-1), A:, :B or A, got '" + std::string(range) + "'");
  };
  if (range.empty()) return sel;
  const std::size_t colon = range.find(':');
  if (colon == std::string_view::npos) {
    if (!number(range, sel.first)) bad();
    sel.end = sel.first + 1;
    return sel;
  }
  const std::string_view a = range.substr(0, colon), b = range.substr(colon + 1);
  if (!a.empty() && !number(a, sel.first)) bad();
  if (!b.empty() && !number(b, sel.end)) bad();
  if (sel.end <= sel.first)
    throw InvalidArgument("--frames " + std::string(range) + ": the end must be after the start (A:B is A to B-1)");
  return sel;
}

std::string capture_summary(const VelodyneCaptureStats& s, const PcapStats& p, std::uint16_t port) {
  std::string out;
  const auto add = [&](std::uint64_t n, const std::string& what) {
    if (n == 0) return;
    out += out.empty() ? "" : ", ";
    out += std::to_string(n) + " " + what;
  };
  std::string head;
  if (s.data_packets == 0) {
    head = "no Velodyne data packets on UDP port " + std::to_string(port);
    if (!s.other_ports.empty()) {
      // The busiest ports first: where the data probably is.
      std::vector<std::pair<std::uint64_t, std::uint16_t>> busy;
      for (const auto& [prt, n] : s.other_ports) busy.emplace_back(n, prt);
      std::sort(busy.begin(), busy.end(), [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
      head += " (UDP traffic on port";
      head += busy.size() > 1 ? "s " : " ";
      for (std::size_t i = 0; i < busy.size() && i < 5; ++i)
        head += (i ? ", " : "") + std::to_string(busy[i].second) + ": " + std::to_string(busy[i].first) + " packets";
      head += busy.size() > 5 ? ", ...; choose the data port with the port option)" : "; choose the data port with the port option)";
    }
  } else {
    head = "decoded " + std::to_string(s.data_packets) + " " + std::string(to_string(s.model)) + " data packets";
  }
  add(s.position_packets, "position packets (port 8308)");
  if (s.other_udp && s.data_packets) {
    std::string ports;
    std::size_t k = 0;
    for (const auto& [prt, n] : s.other_ports) {
      if (k++ == 5) { ports += ", ..."; break; }
      ports += (ports.empty() ? "" : ", ") + std::to_string(prt) + ": " + std::to_string(n);
    }
    add(s.other_udp, "UDP packets on other ports (" + ports + ")");
  }
  add(p.not_ipv4, "non-IPv4 packets");
  add(p.not_udp, "non-UDP IPv4 packets");
  add(p.fragments, "IPv4 fragments");
  add(p.truncated, "packets captured shorter than their headers");
  add(p.malformed, "malformed packets");
  add(p.unsupported_link, "packets of an unsupported link type");
  if (s.bad_packets) add(s.bad_packets, "bad data packets (first: " + s.first_bad_packet + ")");
  add(s.bad_blocks, "bad blocks in data packets");
  add(p.truncated_records, "truncated last record (the recording was cut)");
  std::string text = head;
  if (!out.empty()) text += "; skipped " + out;
  if (!p.stop_reason.empty()) text += "; stopped early: " + p.stop_reason;
  return text;
}

// ------------------------------------------------------------------ encoding

std::vector<std::uint8_t> encode_velodyne_packet(VelodyneModel model, std::span<const VelodyneFiringData> firings,
                                                 std::uint32_t sensor_time_us, std::uint8_t mode) {
  const std::size_t per_block = model == VelodyneModel::Vlp16 ? 2 : 1;
  if (model == VelodyneModel::Auto) throw InvalidArgument("encode_velodyne_packet: the model must be hdl32e or vlp16");
  if (firings.size() != kVelodyneBlocks * per_block)
    throw InvalidArgument("encode_velodyne_packet: a " + std::string(to_string(model)) + " packet holds " +
                          std::to_string(kVelodyneBlocks * per_block) + " firings, got " +
                          std::to_string(firings.size()));
  std::vector<std::uint8_t> out(kVelodynePacketSize, 0);
  for (std::size_t b = 0; b < kVelodyneBlocks; ++b) {
    std::uint8_t* blk = out.data() + 100 * b;
    const VelodyneFiringData& first = firings[b * per_block];
    if (first.azimuth >= kAzimuthUnits) throw InvalidArgument("encode_velodyne_packet: azimuth >= 36000");
    put16(blk, kBlockFlag);
    put16(blk + 2, first.azimuth);
    std::uint8_t* rec = blk + 4;
    for (std::size_t seq = 0; seq < per_block; ++seq) {
      const VelodyneFiringData& f = firings[b * per_block + seq];
      const std::size_t lasers = per_block == 2 ? 16 : 32;
      for (std::size_t l = 0; l < lasers; ++l, rec += 3) {
        put16(rec, f.distance[l]);
        rec[2] = f.intensity[l];
      }
    }
  }
  put32(out.data() + 1200, sensor_time_us);
  out[1204] = mode;
  out[1205] = model == VelodyneModel::Vlp16 ? 0x22 : 0x21;
  return out;
}

std::vector<VelodyneFiringData> firings_from_ordered_frame(const PointCloud& frame,
                                                           const VelodyneCalibration& calibration) {
  calibration.validate();
  for (const auto& l : calibration.lasers)
    if (l.azimuth_offset_deg != 0.0 || l.distance_offset != 0.0 || l.vertical_offset != 0.0 ||
        l.horizontal_offset != 0.0)
      throw InvalidArgument("firings_from_ordered_frame: the calibration has offsets; only plain tables invert here");
  const std::size_t n = calibration.size();
  const std::size_t total = frame.file_points();
  if (total % n != 0)
    throw InvalidArgument("firings_from_ordered_frame: " + std::to_string(total) + " points are not a whole number of " +
                          std::to_string(n) + "-laser firings");
  std::vector<VelodyneFiringData> firings(total / n);
  std::vector<bool> has_azimuth(firings.size(), false);
  for (std::size_t i = 0; i < frame.size(); ++i) {
    const std::size_t k = frame.index_in_file(i);
    const Eigen::Vector3d& p = frame.positions[i];
    const double r = p.norm();
    const double units = std::round(r / calibration.distance_resolution);
    if (units < 0.5) continue;  // a no-return
    if (units > 65535.0)
      throw InvalidArgument("firings_from_ordered_frame: point " + std::to_string(k) + " at " + std::to_string(r) +
                            " m is beyond the packet's range");
    VelodyneFiringData& f = firings[k / n];
    const std::size_t laser = k % n;
    f.distance[laser] = static_cast<std::uint16_t>(units);
    if (frame.has_intensity())
      f.intensity[laser] = static_cast<std::uint8_t>(std::clamp(std::lround(frame.intensity[i]), 0L, 255L));
    if (!has_azimuth[k / n]) {
      double deg = std::atan2(-p.y(), p.x()) * 180.0 / std::numbers::pi;
      long a = std::lround(deg * 100.0) % kAzimuthUnits;
      if (a < 0) a += kAzimuthUnits;
      f.azimuth = static_cast<std::uint16_t>(a);
      has_azimuth[k / n] = true;
    }
  }
  // Firings without a return take the azimuth of the previous one (leading
  // ones: of the first firing with a return).
  std::optional<std::uint16_t> last;
  for (std::size_t k = 0; k < firings.size(); ++k) {
    if (has_azimuth[k]) last = firings[k].azimuth;
    else if (last) firings[k].azimuth = *last;
  }
  const auto first = std::find(has_azimuth.begin(), has_azimuth.end(), true);
  if (first != has_azimuth.end()) {
    const std::size_t k0 = static_cast<std::size_t>(first - has_azimuth.begin());
    for (std::size_t k = 0; k < k0; ++k) firings[k].azimuth = firings[k0].azimuth;
  }
  return firings;
}

void VelodyneCaptureParams::validate() const {
  if (model == VelodyneModel::Auto) throw InvalidArgument("VelodyneCaptureParams: the model must be hdl32e or vlp16");
  if (!(start_time >= 0.0) || !std::isfinite(start_time))
    throw InvalidArgument("VelodyneCaptureParams: start_time must be finite and >= 0");
  pcap.validate();
}

std::string VelodyneCaptureParams::to_json() const {
  return detail::json_text({
      {"model", std::string(to_string(model))}, {"pcap", detail::json_object(pcap.to_json())},
      {"start_time", start_time}, {"sensor", endpoint_json(sensor)}, {"host", endpoint_json(host)},
      {"position_every", position_every}, {"mode", mode}});
}

VelodyneCaptureWriter::VelodyneCaptureWriter(std::ostream& out, const VelodyneCaptureParams& params)
    : params_(params), writer_(out, params.pcap) {
  params_.validate();
}

VelodyneCaptureWriter::~VelodyneCaptureWriter() {
  try {
    finish();
  } catch (...) {  // a destructor must not throw; call finish() to see errors
  }
}

namespace {
double packet_us(VelodyneModel m) { return m == VelodyneModel::Vlp16 ? kVlp16PacketUs : kHdl32ePacketUs; }
std::size_t packet_firings(VelodyneModel m) { return m == VelodyneModel::Vlp16 ? 24 : 12; }
}  // namespace

double VelodyneCaptureWriter::time() const {
  return params_.start_time + static_cast<double>(packets_ + 1) * packet_us(params_.model) * 1e-6;
}

void VelodyneCaptureWriter::add(const VelodyneFiringData& firing) {
  if (firing.azimuth >= kAzimuthUnits) throw InvalidArgument("VelodyneCaptureWriter: azimuth >= 36000");
  pending_.push_back(firing);
  if (pending_.size() == packet_firings(params_.model)) flush_packet();
}

void VelodyneCaptureWriter::finish() {
  if (pending_.empty()) return;
  VelodyneFiringData pad;
  pad.azimuth = pending_.back().azimuth;
  while (pending_.size() < packet_firings(params_.model)) pending_.push_back(pad);
  flush_packet();
}

void VelodyneCaptureWriter::flush_packet() {
  const double us = packet_us(params_.model);
  const double first_firing_us = params_.start_time * 1e6 + static_cast<double>(packets_) * us;
  const auto sensor_time = static_cast<std::uint32_t>(std::fmod(std::floor(first_firing_us), 3600e6));
  const std::vector<std::uint8_t> packet = encode_velodyne_packet(params_.model, pending_, sensor_time, params_.mode);
  const double t = time();
  writer_.write_udp(t, params_.sensor, params_.host, packet);
  pending_.clear();
  ++packets_;
  if (params_.position_every && packets_ % params_.position_every == 0) {
    // A position packet: 512 bytes, timestamp at 198, an NMEA sentence at 206.
    std::vector<std::uint8_t> pos(512, 0);
    put32(pos.data() + 198, sensor_time);
    const std::string nmea = "$GPRMC,000000,V,0000.00,N,00000.00,E,000.0,000.0,010170,,,N*00\r\n";
    std::copy(nmea.begin(), nmea.end(), pos.begin() + 206);
    UdpEndpoint dst = params_.host;
    dst.port = kVelodynePositionPort;
    UdpEndpoint src = params_.sensor;
    src.port = kVelodynePositionPort;
    writer_.write_udp(t, src, dst, pos);
  }
}

}  // namespace svkit
