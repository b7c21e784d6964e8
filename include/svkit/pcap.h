#pragma once
/// \file pcap.h
/// Packet captures: a streaming reader of classic pcap and pcapng files that
/// yields IPv4 UDP datagrams, and a writer of both formats (used to build test
/// captures and benchmarks). svkit's own code, no libpcap.
///
/// Formats read
/// - Classic pcap: both byte orders, microsecond (magic 0xa1b2c3d4) and
///   nanosecond (0xa1b23c4d) timestamps, version 2.x.
/// - pcapng: any number of sections (each with its own byte order) and
///   interfaces; Enhanced, Simple and obsolete Packet Blocks; `if_tsresol` and
///   `if_tsoffset`; every other block type is skipped.
/// - Link types: Ethernet (1, with up to two 802.1Q/802.1ad VLAN tags), Linux
///   cooked capture SLL (113) and SLL2 (276), raw IP (101, 228), BSD loopback
///   (0, 108). IPv4 only: IPv6, ARP, other protocols and IPv4 fragments are
///   skipped and counted (Velodyne packets are never fragmented).
///
/// Robustness
/// - Every length is checked against the format's limits and the bytes left
///   before anything is allocated or read: a record longer than
///   kMaxPcapRecord (pcap) or a block longer than kMaxPcapngBlock (pcapng) is
///   corrupt. No input makes the reader allocate more than that.
/// - A file that is not a capture, or whose file header is cut short, throws
///   svkit::FormatError at construction. Past the header nothing throws: a
///   record cut short by the end of the file (an interrupted recording) ends
///   the stream and is counted in PcapStats::truncated_records; a corrupt
///   record header (a length no capture can have: the reader has lost the
///   record boundaries) ends the stream with PcapStats::stop_reason set.
///   Packets that do not parse as IPv4 UDP are counted by reason and skipped.
///
/// Complexity: O(bytes) time, O(largest record) memory; nothing is kept
/// between records, so a capture of any size streams.
///
/// Example
/// \code
///   svkit::PcapReader reader("capture.pcap");
///   svkit::UdpDatagram d;
///   while (reader.next_udp(d))
///     if (d.dst_port == 2368) use(d.payload, d.timestamp);
///   // reader.stats(): counts of everything skipped
/// \endcode
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace svkit {

/// Longest classic-pcap record accepted [bytes] (libpcap's largest snap length).
inline constexpr std::uint32_t kMaxPcapRecord = 262144;
/// Longest pcapng block accepted [bytes] (Wireshark's limit).
inline constexpr std::uint32_t kMaxPcapngBlock = 16u * 1024u * 1024u;

enum class CaptureFormat { Pcap, PcapNg };
[[nodiscard]] std::string_view to_string(CaptureFormat format);

/// Link-layer header types (the LINKTYPE_* values of the pcap specification)
/// that svkit decodes.
namespace link_type {
inline constexpr std::uint32_t kNull = 0;        ///< BSD loopback, address family in the writer's byte order
inline constexpr std::uint32_t kEthernet = 1;    ///< IEEE 802.3 Ethernet
inline constexpr std::uint32_t kRaw = 101;       ///< raw IPv4 or IPv6
inline constexpr std::uint32_t kLoop = 108;      ///< OpenBSD loopback, address family big-endian
inline constexpr std::uint32_t kLinuxSll = 113;  ///< Linux cooked capture v1
inline constexpr std::uint32_t kIpv4 = 228;      ///< raw IPv4
inline constexpr std::uint32_t kLinuxSll2 = 276; ///< Linux cooked capture v2
}  // namespace link_type

/// One captured packet as stored in the file.
struct PcapPacket {
  std::uint64_t index = 0;            ///< record number among the packets of the file, from 0
  std::uint64_t offset = 0;           ///< byte offset of the record (pcap) or block (pcapng)
  double timestamp = 0.0;             ///< capture time [s since the Unix epoch]
  std::uint32_t link_type = 0;        ///< LINKTYPE_* of the packet's interface
  std::uint32_t original_length = 0;  ///< length on the wire [bytes] (>= data.size() unless the writer lied)
  std::span<const std::uint8_t> data; ///< captured bytes; valid until the next call on the reader
};

/// An IPv4 UDP datagram found in a packet.
struct UdpDatagram {
  std::uint64_t index = 0;  ///< PcapPacket::index of its packet
  double timestamp = 0.0;   ///< capture time [s since the Unix epoch]
  std::array<std::uint8_t, 4> src_ip{}, dst_ip{};
  std::uint16_t src_port = 0, dst_port = 0;
  std::span<const std::uint8_t> payload;  ///< UDP payload; valid until the next call on the reader
};

/// Why a packet is not an IPv4 UDP datagram.
enum class UdpParse {
  Ok,
  UnsupportedLink,  ///< link type not in the list above
  NotIpv4,          ///< ARP, IPv6, LLDP, ...
  NotUdp,           ///< IPv4 with another protocol (TCP, ICMP, ...)
  Fragment,         ///< IPv4 fragment (more-fragments flag or a fragment offset)
  Truncated,        ///< the capture holds less than the IP/UDP headers announce (snap length)
  Malformed,        ///< impossible header field (IHL < 5, UDP length < 8 or beyond the IP packet, ...)
};
[[nodiscard]] std::string_view to_string(UdpParse reason);

/// Parses the link-layer frame `frame` of type `link_type` down to its UDP
/// payload. Pure function of the bytes, never throws. `out.payload` points into
/// `frame`; index and timestamp are left as they are.
[[nodiscard]] UdpParse parse_udp(std::span<const std::uint8_t> frame, std::uint32_t link_type, UdpDatagram& out);

/// What the reader met so far. Every packet is counted exactly once in
/// `udp` or one of the skip counters: packets == udp + unsupported_link +
/// not_ipv4 + not_udp + fragments + truncated + malformed.
struct PcapStats {
  std::uint64_t bytes = 0;             ///< bytes consumed so far (file header included)
  std::uint64_t packets = 0;           ///< packet records read
  std::uint64_t udp = 0;               ///< IPv4 UDP datagrams (any port)
  std::uint64_t unsupported_link = 0;  ///< packets of a link type svkit does not decode
  std::uint64_t not_ipv4 = 0;
  std::uint64_t not_udp = 0;
  std::uint64_t fragments = 0;
  std::uint64_t truncated = 0;          ///< packets captured shorter than their headers announce
  std::uint64_t malformed = 0;
  std::uint64_t truncated_records = 0;  ///< records cut by the end of the file (0 or 1)
  std::uint64_t skipped_blocks = 0;     ///< pcapng blocks that hold no packet (statistics, name resolution, ...)
  std::uint64_t sections = 0;           ///< pcapng sections (1 for classic pcap)
  double first_timestamp = 0.0;         ///< capture time of the first packet [s] (0 without packets)
  double last_timestamp = 0.0;          ///< capture time of the last packet [s]
  /// Empty unless reading stopped early at a corrupt record or block: then
  /// what was wrong and at which byte offset.
  std::string stop_reason;
};

/// Streaming reader of pcap and pcapng captures (see the file comment).
class PcapReader {
 public:
  /// Opens a file. Throws IoError when it cannot be opened, FormatError when
  /// it is not a pcap/pcapng file (the message names the file and its first bytes).
  explicit PcapReader(const std::filesystem::path& path);
  /// Reads from a stream that outlives the reader; `name` appears in messages.
  explicit PcapReader(std::istream& in, std::string name = "<stream>");
  /// Reads from bytes in memory that outlive the reader (fuzzing entry point).
  explicit PcapReader(std::span<const std::uint8_t> bytes, std::string name = "<memory>");
  ~PcapReader();
  PcapReader(PcapReader&&) noexcept;
  PcapReader& operator=(PcapReader&&) noexcept;

  /// The next packet record; false at the end of the capture.
  [[nodiscard]] bool next_packet(PcapPacket& packet);
  /// The next IPv4 UDP datagram; packets that are not are counted and skipped.
  [[nodiscard]] bool next_udp(UdpDatagram& datagram);

  [[nodiscard]] const PcapStats& stats() const;
  [[nodiscard]] CaptureFormat format() const;
  [[nodiscard]] bool big_endian() const;        ///< byte order of the (first) section
  [[nodiscard]] bool nanosecond() const;        ///< classic pcap with nanosecond timestamps
  [[nodiscard]] std::uint32_t link_type() const;///< link type of the file (pcap) or first interface (pcapng; 0 before one is seen)
  /// Size of the input [bytes] when known (files and memory), else 0.
  [[nodiscard]] std::uint64_t size() const;
  [[nodiscard]] const std::string& name() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// True when the file starts with a pcap or pcapng magic number (false when it
/// cannot be opened or is shorter than 4 bytes).
[[nodiscard]] bool is_capture_file(const std::filesystem::path& path);

/// True for the extensions .pcap, .pcapng and .cap (any case), and for any
/// file that is_capture_file: how the CLI tells captures from point clouds.
[[nodiscard]] bool looks_like_capture(const std::filesystem::path& path);

/// Options of PcapWriter.
struct PcapWriterOptions {
  CaptureFormat format = CaptureFormat::Pcap;
  bool big_endian = false;  ///< byte order of the headers (payload bytes are written as given)
  bool nanosecond = false;  ///< pcap: nanosecond magic; pcapng: if_tsresol = 9
  std::uint32_t link_type = link_type::kEthernet;  ///< kEthernet, kLinuxSll or kRaw for write_udp
  std::uint32_t snap_length = 65535;               ///< declared snap length [bytes], >= 1
  void validate() const;  ///< throws InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// An IPv4 address and UDP port.
struct UdpEndpoint {
  std::array<std::uint8_t, 4> ip{};
  std::uint16_t port = 0;
};

/// Writes a capture to a stream that outlives the writer. Not thread-safe.
class PcapWriter {
 public:
  /// Writes the file header (pcap) or section header and interface block (pcapng).
  explicit PcapWriter(std::ostream& out, const PcapWriterOptions& options = {});
  /// One packet record holding `frame` (link-layer bytes) as captured;
  /// `original_length` 0 means frame.size(). `timestamp` in s since the epoch, >= 0.
  void write_packet(double timestamp, std::span<const std::uint8_t> frame, std::uint32_t original_length = 0);
  /// An IPv4 UDP datagram wrapped in the link layer of the options (IP
  /// checksum computed, UDP checksum 0 = none).
  void write_udp(double timestamp, const UdpEndpoint& src, const UdpEndpoint& dst,
                 std::span<const std::uint8_t> payload);
  /// The link-layer frame write_udp would write (for tests that corrupt or cut it).
  [[nodiscard]] std::vector<std::uint8_t> udp_frame(const UdpEndpoint& src, const UdpEndpoint& dst,
                                                    std::span<const std::uint8_t> payload) const;
  [[nodiscard]] const PcapWriterOptions& options() const { return options_; }

 private:
  std::ostream& out_;
  PcapWriterOptions options_;
  std::uint16_t ip_id_ = 0;
};

}  // namespace svkit
