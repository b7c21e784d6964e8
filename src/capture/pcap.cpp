// pcap / pcapng reader and writer (pcap.h). Formats: the classic libpcap file
// format (draft-ietf-opsawg-pcap) and pcapng (draft-ietf-opsawg-pcapng).
#include "svkit/pcap.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>
#include <ostream>
#include <string>
#include <utility>

#include "core/json_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

constexpr std::uint32_t kPcapMagicUs = 0xa1b2c3d4;
constexpr std::uint32_t kPcapMagicNs = 0xa1b23c4d;
constexpr std::uint32_t kPcapngShb = 0x0A0D0D0A;
constexpr std::uint32_t kPcapngBom = 0x1A2B3C4D;
constexpr std::uint32_t kBlockIdb = 1, kBlockOpb = 2, kBlockSpb = 3, kBlockEpb = 6;

std::uint16_t load16(const std::uint8_t* p, bool be) {
  return be ? static_cast<std::uint16_t>(p[0] << 8 | p[1]) : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
}
std::uint32_t load32(const std::uint8_t* p, bool be) {
  return be ? (std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | p[3])
            : (std::uint32_t(p[3]) << 24 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[1]) << 8 | p[0]);
}
std::uint64_t load64(const std::uint8_t* p, bool be) {
  const std::uint64_t a = load32(p, be), b = load32(p + 4, be);
  return be ? (a << 32 | b) : (b << 32 | a);
}
std::uint16_t be16(const std::uint8_t* p) { return load16(p, true); }

void store16(std::uint8_t* p, std::uint16_t v, bool be) {
  if (be) {
    p[0] = std::uint8_t(v >> 8), p[1] = std::uint8_t(v);
  } else {
    p[0] = std::uint8_t(v), p[1] = std::uint8_t(v >> 8);
  }
}
void store32(std::uint8_t* p, std::uint32_t v, bool be) {
  for (int i = 0; i < 4; ++i) p[be ? 3 - i : i] = std::uint8_t(v >> (8 * i));
}

std::string hex_bytes(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%02x", p[i]);
    if (i) s += ' ';
    s += buf;
  }
  return s;
}

// Byte sources: a stream (size unknown unless it is a file) or memory.
class Source {
 public:
  virtual ~Source() = default;
  // Reads up to n bytes; fewer only at the end of the input.
  virtual std::size_t read(std::uint8_t* dst, std::size_t n) = 0;
  // Bytes left when known, else UINT64_MAX.
  [[nodiscard]] virtual std::uint64_t remaining() const = 0;
  [[nodiscard]] virtual std::uint64_t size() const = 0;
};

class MemorySource final : public Source {
 public:
  explicit MemorySource(std::span<const std::uint8_t> b) : bytes_(b) {}
  std::size_t read(std::uint8_t* dst, std::size_t n) override {
    n = std::min<std::size_t>(n, bytes_.size() - pos_);
    if (n) std::memcpy(dst, bytes_.data() + pos_, n);
    pos_ += n;
    return n;
  }
  std::uint64_t remaining() const override { return bytes_.size() - pos_; }
  std::uint64_t size() const override { return bytes_.size(); }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
};

class StreamSource : public Source {
 public:
  explicit StreamSource(std::istream& in, std::uint64_t size = 0) : in_(in), size_(size) {}
  std::size_t read(std::uint8_t* dst, std::size_t n) override {
    if (!in_.good() || n == 0) return 0;
    in_.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n));
    const auto got = static_cast<std::size_t>(in_.gcount());
    pos_ += got;
    return got;
  }
  std::uint64_t remaining() const override { return size_ ? (size_ > pos_ ? size_ - pos_ : 0) : UINT64_MAX; }
  std::uint64_t size() const override { return size_; }

 private:
  std::istream& in_;
  std::uint64_t size_;
  std::uint64_t pos_ = 0;
};

class FileSource final : public Source {
 public:
  explicit FileSource(const std::filesystem::path& path) : buffer_(1 << 20) {
    file_.rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    file_.open(path, std::ios::binary);
    if (!file_) throw IoError(path.string() + ": cannot open for reading");
    std::error_code ec;
    const auto sz = std::filesystem::file_size(path, ec);
    stream_ = std::make_unique<StreamSource>(file_, ec ? 0 : sz);
  }
  std::size_t read(std::uint8_t* dst, std::size_t n) override { return stream_->read(dst, n); }
  std::uint64_t remaining() const override { return stream_->remaining(); }
  std::uint64_t size() const override { return stream_->size(); }

 private:
  std::vector<char> buffer_;
  std::ifstream file_;
  std::unique_ptr<StreamSource> stream_;
};

struct Interface {
  std::uint32_t link_type = 0;
  std::uint32_t snap_length = 0;
  bool pow2 = false;            // resolution 2^-exponent, else 10^-exponent
  unsigned exponent = 6;
  double offset = 0.0;          // if_tsoffset [s]
};

}  // namespace

std::string_view to_string(CaptureFormat format) { return format == CaptureFormat::Pcap ? "pcap" : "pcapng"; }

std::string_view to_string(UdpParse reason) {
  switch (reason) {
    case UdpParse::Ok: return "ok";
    case UdpParse::UnsupportedLink: return "unsupported link type";
    case UdpParse::NotIpv4: return "not IPv4";
    case UdpParse::NotUdp: return "not UDP";
    case UdpParse::Fragment: return "IPv4 fragment";
    case UdpParse::Truncated: return "truncated";
    case UdpParse::Malformed: return "malformed";
  }
  return "?";
}

UdpParse parse_udp(std::span<const std::uint8_t> frame, std::uint32_t link_type, UdpDatagram& out) {
  const std::uint8_t* p = frame.data();
  std::size_t n = frame.size();
  std::size_t ip = 0;  // offset of the IP header
  switch (link_type) {
    case link_type::kEthernet: {
      if (n < 14) return UdpParse::Truncated;
      std::size_t off = 12;
      std::uint16_t type = be16(p + off);
      for (int tags = 0; tags < 2 && (type == 0x8100 || type == 0x88A8 || type == 0x9100); ++tags) {
        off += 4;
        if (n < off + 2) return UdpParse::Truncated;
        type = be16(p + off);
      }
      if (type != 0x0800) return UdpParse::NotIpv4;
      ip = off + 2;
      break;
    }
    case link_type::kLinuxSll:
      if (n < 16) return UdpParse::Truncated;
      if (be16(p + 14) != 0x0800) return UdpParse::NotIpv4;
      ip = 16;
      break;
    case link_type::kLinuxSll2:
      if (n < 20) return UdpParse::Truncated;
      if (be16(p) != 0x0800) return UdpParse::NotIpv4;
      ip = 20;
      break;
    case link_type::kRaw:
    case link_type::kIpv4:
      ip = 0;
      break;
    case link_type::kNull:
    case link_type::kLoop: {
      if (n < 4) return UdpParse::Truncated;
      // AF_INET is 2 everywhere; kNull stores it in the writer's byte order.
      const std::uint32_t le = load32(p, false), be = load32(p, true);
      if (!(be == 2 || (link_type == link_type::kNull && le == 2))) return UdpParse::NotIpv4;
      ip = 4;
      break;
    }
    default:
      return UdpParse::UnsupportedLink;
  }
  if (n < ip + 1) return UdpParse::Truncated;
  if ((p[ip] >> 4) != 4) return UdpParse::NotIpv4;
  if (n < ip + 20) return UdpParse::Truncated;
  const std::size_t ihl = std::size_t(p[ip] & 0x0F) * 4;
  if (ihl < 20) return UdpParse::Malformed;
  const std::size_t total = be16(p + ip + 2);
  if (total < ihl) return UdpParse::Malformed;
  const std::uint16_t frag = be16(p + ip + 6);
  if ((frag & 0x2000) || (frag & 0x1FFF)) return UdpParse::Fragment;
  if (p[ip + 9] != 17) return UdpParse::NotUdp;
  if (n < ip + total) return UdpParse::Truncated;
  if (total < ihl + 8) return UdpParse::Malformed;
  const std::size_t udp = ip + ihl;
  const std::size_t udp_len = be16(p + udp + 4);
  if (udp_len < 8 || udp_len > total - ihl) return UdpParse::Malformed;
  std::memcpy(out.src_ip.data(), p + ip + 12, 4);
  std::memcpy(out.dst_ip.data(), p + ip + 16, 4);
  out.src_port = be16(p + udp);
  out.dst_port = be16(p + udp + 2);
  out.payload = frame.subspan(udp + 8, udp_len - 8);
  (void)n;
  return UdpParse::Ok;
}

// ------------------------------------------------------------------ reader

struct PcapReader::Impl {
  std::string name;
  std::unique_ptr<Source> source;
  CaptureFormat format = CaptureFormat::Pcap;
  bool big_endian = false;   // classic pcap, or the current pcapng section
  bool first_big_endian = false;
  bool nanosecond = false;
  std::uint32_t link_type = 0;
  std::uint32_t snap_length = 0;
  std::vector<Interface> interfaces;  // pcapng, current section
  bool first_interface_seen = false;
  std::uint32_t first_link_type = 0;
  PcapStats stats;
  std::vector<std::uint8_t> buffer;
  bool ended = false;
  PcapPacket current;

  std::size_t read(std::uint8_t* dst, std::size_t n) {
    const std::size_t got = source->read(dst, n);
    stats.bytes += got;
    return got;
  }

  // Reads exactly n bytes into buffer (resized). The allocation never exceeds
  // the bytes that actually exist: when the size is known it is checked
  // first, otherwise the buffer grows as data arrive. False when cut short.
  bool read_buffer(std::size_t n) {
    const std::uint64_t left = source->remaining();
    if (left != UINT64_MAX) {
      if (left < n) {
        buffer.resize(static_cast<std::size_t>(left));
        read(buffer.data(), buffer.size());
        return false;
      }
      buffer.resize(n);
      return read(buffer.data(), n) == n;
    }
    constexpr std::size_t kChunk = 1 << 16;
    buffer.clear();
    std::size_t have = 0;
    while (have < n) {
      const std::size_t want = std::min(kChunk, n - have);
      buffer.resize(have + want);
      const std::size_t got = read(buffer.data() + have, want);
      have += got;
      if (got < want) {
        buffer.resize(have);
        return false;
      }
    }
    return true;
  }

  void stop(std::string reason) {
    stats.stop_reason = std::move(reason);
    ended = true;
  }
  void truncated_end() {
    ++stats.truncated_records;
    ended = true;
  }

  [[noreturn]] void bad_header(const std::string& what) const { throw FormatError(name + ": " + what); }

  void open() {
    std::uint8_t magic[4];
    const std::size_t got = read(magic, 4);
    if (got < 4)
      bad_header(got == 0 ? "empty file, not a pcap or pcapng capture"
                          : "only " + std::to_string(got) + " bytes, not a pcap or pcapng capture");
    const std::uint32_t le = load32(magic, false), be = load32(magic, true);
    if (le == kPcapngShb) {
      format = CaptureFormat::PcapNg;
      std::uint8_t rest[4];
      if (read(rest, 4) < 4) bad_header("pcapng section header cut short");
      if (!read_section_header(0, rest, true)) bad_header(stats.stop_reason);
      first_big_endian = big_endian;
      return;
    }
    if (le == kPcapMagicUs || le == kPcapMagicNs) {
      big_endian = false;
    } else if (be == kPcapMagicUs || be == kPcapMagicNs) {
      big_endian = true;
    } else {
      std::string hint;
      if (std::memcmp(magic, "# .P", 4) == 0 || std::memcmp(magic, "VERS", 4) == 0) hint = " (it looks like a PCD file)";
      if (std::memcmp(magic, "ply", 3) == 0) hint = " (it looks like a PLY file)";
      if (le == 0xa1b2cd34 || be == 0xa1b2cd34) hint = " (the modified pcap format of old Red Hat tcpdump is not supported)";
      bad_header("not a pcap or pcapng capture: starts with bytes " + hex_bytes(magic, 4) + hint);
    }
    nanosecond = (big_endian ? be : le) == kPcapMagicNs;
    first_big_endian = big_endian;
    std::uint8_t h[20];
    if (read(h, 20) < 20) bad_header("pcap file header cut short (24 bytes expected)");
    const std::uint16_t major = load16(h, big_endian), minor = load16(h + 2, big_endian);
    if (major != 2)
      bad_header("unsupported pcap version " + std::to_string(major) + "." + std::to_string(minor) + " (2.x expected)");
    snap_length = load32(h + 12, big_endian);
    link_type = load32(h + 16, big_endian) & 0x03FFFFFF;  // upper bits: FCS information
    stats.sections = 1;
  }

  // pcapng Section Header Block. `head` = the 4 bytes after the block type
  // (total length, still in an unknown byte order).
  bool read_section_header(std::uint64_t offset, const std::uint8_t* head, bool at_open) {
    std::uint8_t bom[4];
    if (read(bom, 4) < 4) {
      if (at_open) stop("pcapng section header cut short");
      else truncated_end();
      return false;
    }
    if (load32(bom, false) == kPcapngBom) {
      big_endian = false;
    } else if (load32(bom, true) == kPcapngBom) {
      big_endian = true;
    } else {
      stop("pcapng section header at byte " + std::to_string(offset) + ": bad byte-order magic " + hex_bytes(bom, 4));
      return false;
    }
    const std::uint32_t total = load32(head, big_endian);
    if (total < 28 || total % 4 || total > kMaxPcapngBlock) {
      stop("pcapng section header at byte " + std::to_string(offset) + ": impossible block length " +
           std::to_string(total));
      return false;
    }
    if (!read_buffer(total - 12)) {
      if (at_open) stop("pcapng section header cut short");
      else truncated_end();
      return false;
    }
    const std::uint16_t major = load16(buffer.data(), big_endian);
    if (major != 1) {
      stop("pcapng section at byte " + std::to_string(offset) + ": unsupported version " + std::to_string(major));
      return false;
    }
    if (load32(buffer.data() + buffer.size() - 4, big_endian) != total) {
      stop("pcapng section header at byte " + std::to_string(offset) + ": trailing block length differs");
      return false;
    }
    interfaces.clear();
    ++stats.sections;
    return true;
  }

  void read_interface(const std::uint8_t* body, std::size_t len) {
    Interface itf;
    if (len >= 8) {
      itf.link_type = load16(body, big_endian);
      itf.snap_length = load32(body + 4, big_endian);
      std::size_t off = 8;
      while (off + 4 <= len) {
        const std::uint16_t code = load16(body + off, big_endian), olen = load16(body + off + 2, big_endian);
        off += 4;
        if (code == 0 || olen > len - off) break;
        if (code == 9 && olen >= 1) {
          const std::uint8_t v = body[off];
          itf.pow2 = (v & 0x80) != 0;
          itf.exponent = v & 0x7F;
          if ((!itf.pow2 && itf.exponent > 19) || (itf.pow2 && itf.exponent > 63)) itf.pow2 = false, itf.exponent = 6;
        } else if (code == 14 && olen >= 8) {
          itf.offset = static_cast<double>(static_cast<std::int64_t>(load64(body + off, big_endian)));
        }
        off += (std::size_t(olen) + 3) & ~std::size_t(3);
      }
    }
    if (!first_interface_seen) {
      first_interface_seen = true;
      first_link_type = itf.link_type;
    }
    interfaces.push_back(itf);
  }

  static double timestamp(const Interface& itf, std::uint64_t units) {
    if (itf.pow2) return std::ldexp(static_cast<double>(units), -static_cast<int>(itf.exponent)) + itf.offset;
    std::uint64_t div = 1;
    for (unsigned i = 0; i < itf.exponent; ++i) div *= 10;
    return static_cast<double>(units / div) + static_cast<double>(units % div) / static_cast<double>(div) + itf.offset;
  }

  void deliver(PcapPacket& packet, std::uint64_t offset, double ts, std::uint32_t link, std::uint32_t orig,
               std::size_t data_offset, std::size_t caplen) {
    packet.index = stats.packets++;
    packet.offset = offset;
    packet.timestamp = ts;
    packet.link_type = link;
    packet.original_length = orig;
    packet.data = std::span<const std::uint8_t>(buffer.data() + data_offset, caplen);
    if (packet.index == 0) stats.first_timestamp = ts;
    stats.last_timestamp = ts;
  }

  bool next_classic(PcapPacket& packet) {
    const std::uint64_t offset = stats.bytes;
    std::uint8_t h[16];
    const std::size_t got = read(h, 16);
    if (got == 0) return ended = true, false;
    if (got < 16) return truncated_end(), false;
    const std::uint32_t sec = load32(h, big_endian), frac = load32(h + 4, big_endian);
    const std::uint32_t incl = load32(h + 8, big_endian), orig = load32(h + 12, big_endian);
    if (incl > kMaxPcapRecord) {
      stop("record " + std::to_string(stats.packets) + " at byte " + std::to_string(offset) + " announces " +
           std::to_string(incl) + " captured bytes (more than " + std::to_string(kMaxPcapRecord) +
           "): corrupt record header, the rest of the file is not read");
      return false;
    }
    if (!read_buffer(incl)) return truncated_end(), false;
    const double ts = static_cast<double>(sec) + static_cast<double>(frac) / (nanosecond ? 1e9 : 1e6);
    deliver(packet, offset, ts, link_type, orig, 0, incl);
    return true;
  }

  bool next_pcapng(PcapPacket& packet) {
    while (true) {
      const std::uint64_t offset = stats.bytes;
      std::uint8_t h[8];
      const std::size_t got = read(h, 8);
      if (got == 0) return ended = true, false;
      if (got < 8) return truncated_end(), false;
      if (load32(h, false) == kPcapngShb) {
        if (!read_section_header(offset, h + 4, false)) return false;
        continue;
      }
      const std::uint32_t type = load32(h, big_endian), total = load32(h + 4, big_endian);
      if (total < 12 || total % 4 || total > kMaxPcapngBlock) {
        stop("pcapng block at byte " + std::to_string(offset) + " has an impossible length " + std::to_string(total) +
             ": corrupt block header, the rest of the file is not read");
        return false;
      }
      if (!read_buffer(total - 8)) return truncated_end(), false;
      if (load32(buffer.data() + buffer.size() - 4, big_endian) != total) {
        stop("pcapng block at byte " + std::to_string(offset) +
             ": trailing block length differs from the leading one (corrupt), the rest of the file is not read");
        return false;
      }
      const std::uint8_t* body = buffer.data();
      const std::size_t len = buffer.size() - 4;
      const auto malformed = [&] {
        // The block boundaries hold: count the packet and go on.
        ++stats.packets;
        ++stats.malformed;
      };
      switch (type) {
        case kBlockIdb:
          read_interface(body, len);
          continue;
        case kBlockEpb:
        case kBlockOpb: {
          if (len < 20) { malformed(); continue; }
          const bool epb = type == kBlockEpb;
          const std::uint32_t iface = epb ? load32(body, big_endian) : load16(body, big_endian);
          const std::uint64_t units = std::uint64_t(load32(body + 4, big_endian)) << 32 | load32(body + 8, big_endian);
          const std::uint32_t caplen = load32(body + 12, big_endian), orig = load32(body + 16, big_endian);
          if (iface >= interfaces.size() || caplen > len - 20) { malformed(); continue; }
          const Interface& itf = interfaces[iface];
          deliver(packet, offset, timestamp(itf, units), itf.link_type, orig, 20, caplen);
          return true;
        }
        case kBlockSpb: {
          if (len < 4 || interfaces.empty()) { malformed(); continue; }
          const std::uint32_t orig = load32(body, big_endian);
          std::size_t caplen = std::min<std::size_t>(orig, len - 4);
          if (interfaces[0].snap_length) caplen = std::min<std::size_t>(caplen, interfaces[0].snap_length);
          deliver(packet, offset, 0.0, interfaces[0].link_type, orig, 4, caplen);
          return true;
        }
        default:
          ++stats.skipped_blocks;
          continue;
      }
    }
  }
};

PcapReader::PcapReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  impl_->name = path.string();
  impl_->source = std::make_unique<FileSource>(path);
  impl_->open();
}

PcapReader::PcapReader(std::istream& in, std::string name) : impl_(std::make_unique<Impl>()) {
  impl_->name = std::move(name);
  impl_->source = std::make_unique<StreamSource>(in);
  impl_->open();
}

PcapReader::PcapReader(std::span<const std::uint8_t> bytes, std::string name) : impl_(std::make_unique<Impl>()) {
  impl_->name = std::move(name);
  impl_->source = std::make_unique<MemorySource>(bytes);
  impl_->open();
}

PcapReader::~PcapReader() = default;
PcapReader::PcapReader(PcapReader&&) noexcept = default;
PcapReader& PcapReader::operator=(PcapReader&&) noexcept = default;

bool PcapReader::next_packet(PcapPacket& packet) {
  if (impl_->ended) return false;
  return impl_->format == CaptureFormat::Pcap ? impl_->next_classic(packet) : impl_->next_pcapng(packet);
}

bool PcapReader::next_udp(UdpDatagram& datagram) {
  PcapPacket& p = impl_->current;
  PcapStats& s = impl_->stats;
  while (next_packet(p)) {
    switch (parse_udp(p.data, p.link_type, datagram)) {
      case UdpParse::Ok:
        ++s.udp;
        datagram.index = p.index;
        datagram.timestamp = p.timestamp;
        return true;
      case UdpParse::UnsupportedLink: ++s.unsupported_link; break;
      case UdpParse::NotIpv4: ++s.not_ipv4; break;
      case UdpParse::NotUdp: ++s.not_udp; break;
      case UdpParse::Fragment: ++s.fragments; break;
      case UdpParse::Truncated: ++s.truncated; break;
      case UdpParse::Malformed: ++s.malformed; break;
    }
  }
  return false;
}

const PcapStats& PcapReader::stats() const { return impl_->stats; }
CaptureFormat PcapReader::format() const { return impl_->format; }
bool PcapReader::big_endian() const { return impl_->first_big_endian; }
bool PcapReader::nanosecond() const { return impl_->nanosecond; }
std::uint32_t PcapReader::link_type() const {
  return impl_->format == CaptureFormat::Pcap ? impl_->link_type : impl_->first_link_type;
}
std::uint64_t PcapReader::size() const { return impl_->source->size(); }
const std::string& PcapReader::name() const { return impl_->name; }

bool is_capture_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::uint8_t m[4];
  if (!in.read(reinterpret_cast<char*>(m), 4)) return false;
  const std::uint32_t le = load32(m, false), be = load32(m, true);
  return le == kPcapngShb || le == kPcapMagicUs || le == kPcapMagicNs || be == kPcapMagicUs || be == kPcapMagicNs;
}

bool looks_like_capture(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext == ".pcap" || ext == ".pcapng" || ext == ".cap") return true;
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && is_capture_file(path);
}

// ------------------------------------------------------------------ writer

void PcapWriterOptions::validate() const {
  if (snap_length == 0) throw InvalidArgument("PcapWriterOptions: snap_length must be >= 1");
  if (link_type != link_type::kEthernet && link_type != link_type::kLinuxSll && link_type != link_type::kRaw &&
      link_type != link_type::kIpv4 && link_type != link_type::kLinuxSll2 && link_type != link_type::kNull)
    throw InvalidArgument("PcapWriterOptions: link_type " + std::to_string(link_type) +
                          " is not one svkit writes (1, 0, 101, 113, 228, 276)");
}

std::string PcapWriterOptions::to_json() const {
  return detail::json_text({
      {"format", std::string(to_string(format))}, {"big_endian", big_endian}, {"nanosecond", nanosecond},
      {"link_type", link_type}, {"snap_length", snap_length}});
}

namespace {
void put(std::ostream& out, const std::uint8_t* p, std::size_t n) {
  out.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n));
}
}  // namespace

PcapWriter::PcapWriter(std::ostream& out, const PcapWriterOptions& options) : out_(out), options_(options) {
  options_.validate();
  const bool be = options_.big_endian;
  if (options_.format == CaptureFormat::Pcap) {
    std::uint8_t h[24] = {};
    store32(h, options_.nanosecond ? kPcapMagicNs : kPcapMagicUs, be);
    store16(h + 4, 2, be);
    store16(h + 6, 4, be);
    store32(h + 16, options_.snap_length, be);
    store32(h + 20, options_.link_type, be);
    put(out_, h, sizeof h);
    return;
  }
  // Section header (no options) and one interface with if_tsresol.
  std::uint8_t shb[28] = {};
  store32(shb, kPcapngShb, be);
  store32(shb + 4, 28, be);
  store32(shb + 8, kPcapngBom, be);
  store16(shb + 12, 1, be);
  store16(shb + 14, 0, be);
  std::memset(shb + 16, 0xFF, 8);  // section length -1: unknown
  store32(shb + 24, 28, be);
  put(out_, shb, sizeof shb);
  std::uint8_t idb[32] = {};
  store32(idb, kBlockIdb, be);
  store32(idb + 4, 32, be);
  store16(idb + 8, static_cast<std::uint16_t>(options_.link_type), be);
  store32(idb + 12, options_.snap_length, be);
  store16(idb + 16, 9, be);  // if_tsresol
  store16(idb + 18, 1, be);
  idb[20] = options_.nanosecond ? 9 : 6;
  // idb[24..27]: opt_endofopt (zeros)
  store32(idb + 28, 32, be);
  put(out_, idb, sizeof idb);
}

void PcapWriter::write_packet(double timestamp, std::span<const std::uint8_t> frame, std::uint32_t original_length) {
  if (!(timestamp >= 0.0) || !std::isfinite(timestamp))
    throw InvalidArgument("PcapWriter: timestamp must be finite and >= 0");
  const std::size_t limit = options_.format == CaptureFormat::Pcap ? kMaxPcapRecord : kMaxPcapngBlock - 64;
  if (frame.size() > limit) throw InvalidArgument("PcapWriter: packet of " + std::to_string(frame.size()) + " bytes");
  const bool be = options_.big_endian;
  const auto caplen = static_cast<std::uint32_t>(frame.size());
  const std::uint32_t orig = original_length ? original_length : caplen;
  const double scale = options_.nanosecond ? 1e9 : 1e6;
  const auto units = static_cast<std::uint64_t>(std::llround(timestamp * scale));
  if (options_.format == CaptureFormat::Pcap) {
    std::uint8_t h[16];
    const auto per = static_cast<std::uint64_t>(scale);
    store32(h, static_cast<std::uint32_t>(units / per), be);
    store32(h + 4, static_cast<std::uint32_t>(units % per), be);
    store32(h + 8, caplen, be);
    store32(h + 12, orig, be);
    put(out_, h, sizeof h);
    put(out_, frame.data(), frame.size());
    return;
  }
  const std::uint32_t padded = (caplen + 3) & ~3u;
  const std::uint32_t total = 32 + padded;
  std::uint8_t h[28];
  store32(h, kBlockEpb, be);
  store32(h + 4, total, be);
  store32(h + 8, 0, be);
  store32(h + 12, static_cast<std::uint32_t>(units >> 32), be);
  store32(h + 16, static_cast<std::uint32_t>(units), be);
  store32(h + 20, caplen, be);
  store32(h + 24, orig, be);
  put(out_, h, sizeof h);
  put(out_, frame.data(), frame.size());
  const std::uint8_t zeros[4] = {};
  put(out_, zeros, padded - caplen);
  std::uint8_t t[4];
  store32(t, total, be);
  put(out_, t, 4);
}

std::vector<std::uint8_t> PcapWriter::udp_frame(const UdpEndpoint& src, const UdpEndpoint& dst,
                                                std::span<const std::uint8_t> payload) const {
  if (payload.size() > 65535 - 28) throw InvalidArgument("PcapWriter: UDP payload of " + std::to_string(payload.size()) + " bytes");
  std::vector<std::uint8_t> f;
  switch (options_.link_type) {
    case link_type::kEthernet:
      f = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x60, 0x76, 0x88, 0x00, 0x00, 0x01, 0x08, 0x00};
      break;
    case link_type::kLinuxSll:
      f = {0x00, 0x01, 0x00, 0x01, 0x00, 0x06, 0x60, 0x76, 0x88, 0x00, 0x00, 0x01, 0x00, 0x00, 0x08, 0x00};
      break;
    case link_type::kLinuxSll2:
      f = {0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x01, 0x01, 0x06,
           0x60, 0x76, 0x88, 0x00, 0x00, 0x01, 0x00, 0x00};
      break;
    case link_type::kNull:
      f = {0, 0, 0, 0};
      store32(f.data(), 2, options_.big_endian);
      break;
    default:
      break;  // raw IPv4
  }
  const std::size_t ip = f.size();
  const auto total = static_cast<std::uint16_t>(28 + payload.size());
  f.resize(ip + 28 + payload.size());
  std::uint8_t* h = f.data() + ip;
  h[0] = 0x45;
  h[1] = 0;
  store16(h + 2, total, true);
  store16(h + 4, ip_id_, true);
  store16(h + 6, 0x4000, true);  // don't fragment
  h[8] = 64;
  h[9] = 17;
  std::memcpy(h + 12, src.ip.data(), 4);
  std::memcpy(h + 16, dst.ip.data(), 4);
  std::uint32_t sum = 0;
  for (int i = 0; i < 20; i += 2) sum += be16(h + i);
  while (sum >> 16) sum = (sum & 0xFFFF) + (sum >> 16);
  store16(h + 10, static_cast<std::uint16_t>(~sum), true);
  store16(h + 20, src.port, true);
  store16(h + 22, dst.port, true);
  store16(h + 24, static_cast<std::uint16_t>(8 + payload.size()), true);
  if (!payload.empty()) std::memcpy(h + 28, payload.data(), payload.size());
  return f;
}

void PcapWriter::write_udp(double timestamp, const UdpEndpoint& src, const UdpEndpoint& dst,
                           std::span<const std::uint8_t> payload) {
  const std::vector<std::uint8_t> f = udp_frame(src, dst, payload);
  write_packet(timestamp, f);
  ++ip_id_;
}

}  // namespace svkit
