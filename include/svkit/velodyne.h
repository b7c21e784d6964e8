#pragma once
/// \file velodyne.h
/// Velodyne HDL-32E and VLP-16 recordings: laser calibration (the ROS
/// `32db.yaml` format and Velodyne's XML `db.xml`, with built-in defaults),
/// decoding of the 1206-byte UDP data packets, and a frame reader that streams
/// a pcap/pcapng capture (pcap.h) one revolution at a time. Also the inverse,
/// an encoder that writes firings as packets into a capture, used by tests,
/// benchmarks and synthetic recordings. See doc/pcap.md.
///
/// Conventions
/// - Points in the sensor frame of the ROS `velodyne` driver (and of the
///   frames in data/lidar): metres, x forward, y left, z up. The packet
///   azimuth a (0.01 degree units, clockwise seen from above, 0 = forward) and
///   laser elevation e give x = r cos e cos a, y = -r cos e sin a, z = r sin e,
///   with r = distance x distance_resolution; the calibration's offsets are
///   applied as the ROS driver does (decode_point in velodyne.cpp).
/// - Ring = rank of the laser's elevation, 0 = lowest (ties by laser id), as
///   in ROS. Intensity is the packet's byte (0-255) as a float.
/// - HDL-32E: 12 blocks of 32 lasers, one firing per block, all lasers at the
///   block's azimuth. VLP-16: 12 blocks of two firings of 16 lasers; the block
///   azimuth is the first firing's, later lasers get an azimuth interpolated
///   from the next block's (per laser firing time, 2.304 us apart, firings
///   55.296 us apart), as the ROS driver does. Dual-return packets (return
///   mode 0x39) repeat each azimuth in two blocks; both returns are kept.
/// - Zero distances are no-returns and are dropped (counted).
/// - Frames: a new frame starts at the first firing whose azimuth, measured
///   from the cut angle, is smaller than the previous firing's by more than
///   kWrapHysteresisDeg (the sensor's azimuth wrapped past the cut).
///
/// Errors: calibration parsers throw svkit::FormatError naming the source and
/// the line; parameters throw svkit::InvalidArgument. Bad data packets never
/// throw: they are skipped and counted in VelodyneCaptureStats.
///
/// Example
/// \code
///   svkit::VelodyneFrameReader reader("capture.pcap");  // HDL-32E / VLP-16, port 2368
///   svkit::VelodyneFrame frame;
///   while (reader.next(frame)) {
///     // frame.index, frame.timestamp, frame.cloud (positions, intensity, ring)
///   }
///   // reader.stats(): packets decoded and skipped, by reason
/// \endcode
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "svkit/pcap.h"
#include "svkit/point_cloud.h"

namespace svkit {

inline constexpr std::uint16_t kVelodyneDataPort = 2368;      ///< default UDP port of data packets
inline constexpr std::uint16_t kVelodynePositionPort = 8308;  ///< GPS/position packets (ignored)
inline constexpr std::size_t kVelodynePacketSize = 1206;      ///< UDP payload of a data packet [bytes]
inline constexpr std::size_t kVelodyneBlocks = 12;            ///< blocks per data packet
inline constexpr double kWrapHysteresisDeg = 10.0;            ///< backward azimuth steps up to this are jitter, not a wrap

enum class VelodyneModel {
  Auto,    ///< from the packet's product id (0x21 HDL-32E, 0x22 VLP-16; 0 = HDL-32E, older firmware)
  Hdl32e,  ///< 32 lasers, one firing per block
  Vlp16,   ///< 16 lasers, two firings per block
};
/// "auto", "hdl32e", "vlp16".
[[nodiscard]] std::string_view to_string(VelodyneModel model);
/// "auto", "hdl32e" / "hdl-32e", "vlp16" / "vlp-16" (any case); InvalidArgument otherwise.
[[nodiscard]] VelodyneModel parse_velodyne_model(std::string_view name);
/// Lasers of a model (32, 16); 0 for Auto.
[[nodiscard]] int laser_count(VelodyneModel model);

/// Return mode byte of a data packet.
namespace return_mode {
inline constexpr std::uint8_t kStrongest = 0x37;
inline constexpr std::uint8_t kLast = 0x38;
inline constexpr std::uint8_t kDual = 0x39;
}  // namespace return_mode

/// Corrections of one laser (the fields of a ROS calibration entry).
struct LaserCorrection {
  int laser_id = 0;
  double elevation_deg = 0.0;       ///< vertical angle (vert_correction), [-90, 90]
  double azimuth_offset_deg = 0.0;  ///< rot_correction: subtracted from the packet azimuth [deg]
  double distance_offset = 0.0;     ///< dist_correction, added to the measured range [m]
  double vertical_offset = 0.0;     ///< vert_offset_correction [m]
  double horizontal_offset = 0.0;   ///< horiz_offset_correction [m]
};

/// Calibration of a sensor: one entry per laser, lasers[i].laser_id == i.
struct VelodyneCalibration {
  std::vector<LaserCorrection> lasers;  ///< 16 or 32 lasers (empty = "use the model's default")
  double distance_resolution = 0.002;   ///< metres per distance unit, in (0, 1]
  /// Throws InvalidArgument: not 16 or 32 lasers, ids not 0..N-1 in order,
  /// non-finite or out-of-range values.
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
  /// Ring of each laser (see the file comment).
  [[nodiscard]] std::vector<std::uint16_t> rings() const;
  [[nodiscard]] std::size_t size() const { return lasers.size(); }
};

/// Built-in calibration of an HDL-32E (elevations -30.67 to +10.67 degrees,
/// as in data/calib/32db.yaml) or a VLP-16 (-15 to +15 degrees, 2 degrees
/// apart); no offsets. InvalidArgument for Auto.
[[nodiscard]] VelodyneCalibration default_calibration(VelodyneModel model);

/// Parses the ROS velodyne driver's YAML calibration (`lasers:` list of
/// entries with laser_id, vert_correction, rot_correction [rad],
/// dist_correction, vert_offset_correction, horiz_offset_correction [m],
/// in flow `{...}` or block style; `num_lasers`, `distance_resolution`).
/// Unknown keys are ignored; the two-point distance corrections of the
/// HDL-64E (dist_correction_x/y, focal_*) are read but not applied.
[[nodiscard]] VelodyneCalibration parse_calibration_yaml(std::string_view text, const std::string& name = "<text>");
/// Parses Velodyne's XML calibration db (boost serialization: `DB/points_/
/// item/px` with id_, vertCorrection_, rotCorrection_ [deg], distCorrection_,
/// vertOffsetCorrection_, horizOffsetCorrection_ [cm]; `enabled_`;
/// `distLSB_` [cm]). Disabled lasers are dropped.
[[nodiscard]] VelodyneCalibration parse_calibration_xml(std::string_view text, const std::string& name = "<text>");
/// XML when the text starts (after blanks) with '<', YAML otherwise.
[[nodiscard]] VelodyneCalibration parse_calibration(std::string_view text, const std::string& name = "<text>");
/// Reads and parses a calibration file (at most 16 MiB; IoError when it
/// cannot be read).
[[nodiscard]] VelodyneCalibration read_calibration(const std::filesystem::path& path);

/// Model of a packet's product id byte (offset 1205); Auto when unknown.
[[nodiscard]] VelodyneModel model_from_product_id(std::uint8_t product_id);

/// One firing of a decoded packet: its azimuth and its points in the output cloud.
struct VelodyneFiring {
  std::uint16_t azimuth = 0;      ///< 0.01 degree, [0, 36000): the first laser's
  std::uint32_t first_point = 0;  ///< index in the cloud of its first point
  std::uint32_t points = 0;       ///< points appended (no-returns dropped)
};

/// What decode() found in one packet.
struct VelodynePacketInfo {
  std::uint8_t return_mode = 0;
  std::uint8_t product_id = 0;
  std::uint32_t sensor_time_us = 0;  ///< the packet's timestamp [us past the hour]
  std::uint32_t firings = 0;         ///< valid firings in `firing`
  std::array<VelodyneFiring, 2 * kVelodyneBlocks> firing{};
  std::uint32_t bad_blocks = 0;      ///< blocks with a wrong flag or an azimuth >= 36000 (skipped)
  std::uint32_t zero_returns = 0;    ///< no-returns dropped
};

/// Decodes data packets of one model with one calibration. Immutable after
/// construction; decode() is thread-safe.
class VelodyneDecoder {
 public:
  /// Throws InvalidArgument for Auto, or a calibration whose laser count is
  /// not the model's (an empty calibration means default_calibration(model)).
  explicit VelodyneDecoder(VelodyneModel model, VelodyneCalibration calibration = {});
  /// Appends the points of `payload` to `out` (positions, intensity and ring,
  /// which must have equal sizes) and describes the packet in `info`. Returns
  /// false, appending nothing, when the payload is not 1206 bytes or holds no
  /// valid block. O(1) per point: table lookups, no trigonometric call.
  bool decode(std::span<const std::uint8_t> payload, PointCloud& out, VelodynePacketInfo& info) const;
  [[nodiscard]] VelodyneModel model() const { return model_; }
  [[nodiscard]] const VelodyneCalibration& calibration() const { return calibration_; }

 private:
  struct Laser {
    double cos_el, sin_el, cos_rot, sin_rot, dist_offset, vert_offset, horiz_offset;
    double time_fraction;  // VLP-16: firing time of the laser / block duration
    std::uint16_t ring;
  };
  VelodyneModel model_;
  VelodyneCalibration calibration_;
  std::vector<Laser> lasers_;
  bool plain_ = true;  // no offsets and no rotation: the fast path
};

struct VelodyneFrameParams {
  std::uint16_t port = kVelodyneDataPort;  ///< destination UDP port of data packets
  VelodyneModel model = VelodyneModel::Auto;
  VelodyneCalibration calibration;         ///< empty = default_calibration of the model
  double cut_angle_deg = 0.0;              ///< frames start at this azimuth [deg], [0, 360)
  /// A frame that has not wrapped after this many packets is closed anyway
  /// (bounded memory on a stuck or corrupt azimuth) [count], >= 1. The
  /// default is 2.2 s of an HDL-32E (5 Hz spin: 362 packets per frame).
  std::size_t max_frame_packets = 4000;
  void validate() const;  ///< throws InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// One revolution.
struct VelodyneFrame {
  std::size_t index = 0;          ///< from 0, in capture order
  double timestamp = 0.0;         ///< capture time of the packet of its first firing [s since the epoch]
  double end_timestamp = 0.0;     ///< capture time of its last packet [s]
  std::uint32_t sensor_time_us = 0;  ///< sensor timestamp of that first packet [us past the hour]
  std::size_t packets = 0;        ///< data packets with a firing in this frame
  std::size_t firings = 0;
  double start_azimuth_deg = 0.0; ///< azimuth of the first firing [deg]
  double azimuth_span_deg = 0.0;  ///< sweep from the first to the last firing [deg], [0, 360)
  /// A whole turn: began at a cut (or within 1 degree after the cut angle)
  /// and ended at the next cut (or, at the end of the capture, within 1
  /// degree before it); false for partial frames at the ends of a capture and
  /// for frames closed by max_frame_packets.
  bool complete = false;
  PointCloud cloud;               ///< positions, intensity, ring (no file_index)
};

struct VelodyneCaptureStats {
  std::uint64_t data_packets = 0;      ///< decoded packets on the data port
  std::uint64_t position_packets = 0;  ///< UDP packets on port 8308 (ignored)
  std::uint64_t other_udp = 0;         ///< UDP packets on other ports (ignored)
  std::map<std::uint16_t, std::uint64_t> other_ports;  ///< destination port -> packets, of other_udp
  std::uint64_t bad_packets = 0;       ///< on the data port but not a data packet (size, flags, product)
  std::uint64_t bad_blocks = 0;        ///< skipped blocks inside decoded packets
  std::uint64_t zero_returns = 0;      ///< no-returns dropped
  std::uint64_t points = 0;            ///< points in the frames returned so far
  std::uint64_t frames = 0;            ///< frames returned so far
  std::uint64_t forced_splits = 0;     ///< frames closed by max_frame_packets
  VelodyneModel model = VelodyneModel::Auto;  ///< model decoded (Auto before the first data packet)
  std::uint8_t product_id = 0, return_mode = 0;  ///< of the first data packet
  std::string first_bad_packet;        ///< what was wrong with the first bad packet, and where
};

/// Streams the frames of a capture (see the file comment). The memory held is
/// one frame plus one packet, whatever the length of the capture.
class VelodyneFrameReader {
 public:
  /// Throws what PcapReader throws, and InvalidArgument for bad params.
  explicit VelodyneFrameReader(const std::filesystem::path& path, const VelodyneFrameParams& params = {});
  VelodyneFrameReader(std::istream& in, const VelodyneFrameParams& params, std::string name = "<stream>");
  VelodyneFrameReader(std::span<const std::uint8_t> bytes, const VelodyneFrameParams& params,
                      std::string name = "<memory>");
  ~VelodyneFrameReader();
  VelodyneFrameReader(VelodyneFrameReader&&) noexcept;
  VelodyneFrameReader& operator=(VelodyneFrameReader&&) noexcept;

  /// The next frame; false at the end. Packets of an unsupported product
  /// (e.g. 0x28, VLP-32C) are bad packets, named in first_bad_packet, unless
  /// the model is forced in the params.
  [[nodiscard]] bool next(VelodyneFrame& frame);
  [[nodiscard]] const VelodyneCaptureStats& stats() const;
  [[nodiscard]] const PcapReader& pcap() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Which frames of a capture to process: indices first, first + every, ...
/// below end.
struct FrameSelection {
  std::size_t first = 0;
  std::size_t end = SIZE_MAX;  ///< one past the last index; SIZE_MAX = to the end of the capture
  std::size_t every = 1;       ///< step [frames], >= 1
  [[nodiscard]] bool contains(std::size_t index) const {
    return index >= first && index < end && (index - first) % every == 0;
  }
  /// Frames selected, SIZE_MAX when unbounded.
  [[nodiscard]] std::size_t count() const {
    return end == SIZE_MAX ? SIZE_MAX : end <= first ? 0 : (end - first + every - 1) / every;
  }
};
/// "A:B" (A <= index < B), "A:" (from A), ":B", "A" (frame A alone) or ""
/// (all), with step `every`; InvalidArgument on anything else, on B <= A or
/// on every = 0.
[[nodiscard]] FrameSelection parse_frame_selection(std::string_view range, std::size_t every = 1);

/// One paragraph for a user: what was decoded and what was skipped, by
/// reason (position packets, other UDP ports with counts, non-UDP packets,
/// fragments, bad data packets with the first one's problem, a truncated last
/// record, a corrupt tail). When no data packet was found it says so first
/// and names the UDP ports that carried traffic.
[[nodiscard]] std::string capture_summary(const VelodyneCaptureStats& stats, const PcapStats& pcap,
                                          std::uint16_t port = kVelodyneDataPort);

// ------------------------------------------------------------------ encoding

/// One firing to encode: all lasers at one azimuth.
struct VelodyneFiringData {
  std::uint16_t azimuth = 0;                 ///< 0.01 degree, [0, 36000)
  std::array<std::uint16_t, 32> distance{};  ///< per laser id [distance units], 0 = no return
  std::array<std::uint8_t, 32> intensity{};
};

/// A 1206-byte data packet of 12 firings (HDL-32E: lasers 0-31) or 24
/// (VLP-16: lasers 0-15, two firings per block; the second firing's azimuth
/// is not stored, the decoder interpolates it). InvalidArgument on a wrong
/// firing count or an azimuth >= 36000.
[[nodiscard]] std::vector<std::uint8_t> encode_velodyne_packet(VelodyneModel model,
                                                               std::span<const VelodyneFiringData> firings,
                                                               std::uint32_t sensor_time_us,
                                                               std::uint8_t mode = return_mode::kStrongest);

/// The firings of a frame stored the way the ROS driver and data/lidar store
/// HDL-32E / VLP-16 revolutions: N consecutive points per firing in laser-id
/// order (N = calibration size), no-returns as (0,0,0); the file order is the
/// cloud's (file_index), points missing from the cloud are no-returns.
/// Azimuth from the firing's returns, distance = |p| / distance_resolution,
/// both rounded. InvalidArgument when the frame's file points are not a
/// multiple of N or the calibration has offsets (not invertible here).
[[nodiscard]] std::vector<VelodyneFiringData> firings_from_ordered_frame(const PointCloud& frame,
                                                                         const VelodyneCalibration& calibration);

struct VelodyneCaptureParams {
  VelodyneModel model = VelodyneModel::Hdl32e;  ///< Hdl32e or Vlp16
  PcapWriterOptions pcap;
  double start_time = 1.7e9;  ///< capture time of the first packet's first firing [s since the epoch], >= 0
  UdpEndpoint sensor{{192, 168, 1, 201}, 2368};
  UdpEndpoint host{{255, 255, 255, 255}, kVelodyneDataPort};
  std::size_t position_every = 0;  ///< a position packet (port 8308) after every N data packets; 0 = none
  std::uint8_t mode = return_mode::kStrongest;
  void validate() const;  ///< throws InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Writes firings as data packets (sensor timing: HDL-32E 552.96 us per
/// packet, VLP-16 1327.104 us) into a pcap/pcapng stream that outlives it.
class VelodyneCaptureWriter {
 public:
  VelodyneCaptureWriter(std::ostream& out, const VelodyneCaptureParams& params = {});
  /// Buffers one firing; writes a packet when it holds a packet's worth.
  void add(const VelodyneFiringData& firing);
  /// Writes the last, partial packet, padded with empty firings at its last
  /// azimuth (no points, no wrap). Called by the destructor if needed.
  void finish();
  ~VelodyneCaptureWriter();
  VelodyneCaptureWriter(const VelodyneCaptureWriter&) = delete;
  VelodyneCaptureWriter& operator=(const VelodyneCaptureWriter&) = delete;
  [[nodiscard]] std::size_t packets() const { return packets_; }
  /// Capture time of the next packet [s]: mix in other traffic at that time.
  [[nodiscard]] double time() const;
  /// The underlying writer (for other traffic).
  [[nodiscard]] PcapWriter& pcap() { return writer_; }

 private:
  void flush_packet();
  VelodyneCaptureParams params_;
  PcapWriter writer_;
  std::vector<VelodyneFiringData> pending_;
  std::size_t packets_ = 0;
};

}  // namespace svkit
