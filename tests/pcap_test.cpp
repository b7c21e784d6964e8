// The pcap / pcapng reader and writer (pcap.h): round trips through every
// format variant and link type, files assembled byte by byte here (so the
// reader is checked against the specification, not only against our writer),
// skipped traffic counted by reason, truncated and corrupt files, and
// random corruption that must never crash or throw past the file header.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/pcap.h"
#include "test_support.h"

namespace svkit {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::span<const std::uint8_t> as_bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

Bytes payload_of(std::size_t n, std::uint8_t seed) {
  Bytes b(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>(seed + 7 * i);
  return b;
}

const UdpEndpoint kSrc{{192, 168, 1, 201}, 2368};
const UdpEndpoint kDst{{192, 168, 1, 77}, 2368};

// A capture of `n` UDP datagrams of different sizes and ports, 1 ms apart.
std::string write_capture(const PcapWriterOptions& o, int n = 5) {
  std::ostringstream out;
  PcapWriter w(out, o);
  for (int i = 0; i < n; ++i) {
    UdpEndpoint dst = kDst;
    dst.port = static_cast<std::uint16_t>(2368 + i);
    w.write_udp(1700000000.25 + 0.001 * i, kSrc, dst, payload_of(100 + 50 * static_cast<std::size_t>(i), std::uint8_t(i)));
  }
  return out.str();
}

void expect_capture(PcapReader& r, int n, bool exact_ns) {
  UdpDatagram d;
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(r.next_udp(d)) << i;
    EXPECT_EQ(d.index, static_cast<std::uint64_t>(i));
    // Timestamps are stored in us or ns: exact to that resolution (and to a double's rounding near 1.7e9 s).
    EXPECT_NEAR(d.timestamp, 1700000000.25 + 0.001 * i, exact_ns ? 1e-6 : 2e-6);
    EXPECT_EQ(d.src_ip, kSrc.ip);
    EXPECT_EQ(d.dst_ip, kDst.ip);
    EXPECT_EQ(d.src_port, 2368);
    EXPECT_EQ(d.dst_port, 2368 + i);
    const Bytes want = payload_of(100 + 50 * static_cast<std::size_t>(i), std::uint8_t(i));
    ASSERT_EQ(d.payload.size(), want.size());
    EXPECT_TRUE(std::equal(want.begin(), want.end(), d.payload.begin()));
  }
  EXPECT_FALSE(r.next_udp(d));
  EXPECT_EQ(r.stats().packets, static_cast<std::uint64_t>(n));
  EXPECT_EQ(r.stats().udp, static_cast<std::uint64_t>(n));
  EXPECT_EQ(r.stats().truncated_records, 0u);
  EXPECT_TRUE(r.stats().stop_reason.empty()) << r.stats().stop_reason;
}

struct Variant {
  CaptureFormat format;
  bool big_endian, nanosecond;
  std::uint32_t link;
};

class PcapRoundTrip : public ::testing::TestWithParam<Variant> {};

TEST_P(PcapRoundTrip, EveryDatagramComesBackWithItsTimeAddressesAndBytes) {
  const Variant v = GetParam();
  PcapWriterOptions o;
  o.format = v.format;
  o.big_endian = v.big_endian;
  o.nanosecond = v.nanosecond;
  o.link_type = v.link;
  const std::string bytes = write_capture(o);
  PcapReader r(as_bytes(bytes));
  EXPECT_EQ(r.format(), v.format);
  EXPECT_EQ(r.big_endian(), v.big_endian);
  EXPECT_EQ(r.nanosecond(), v.format == CaptureFormat::Pcap && v.nanosecond);
  EXPECT_EQ(r.size(), bytes.size());
  expect_capture(r, 5, v.nanosecond);
  EXPECT_EQ(r.link_type(), v.link);
  EXPECT_EQ(r.stats().bytes, bytes.size());
}

INSTANTIATE_TEST_SUITE_P(
    Formats, PcapRoundTrip,
    ::testing::Values(Variant{CaptureFormat::Pcap, false, false, link_type::kEthernet},
                      Variant{CaptureFormat::Pcap, true, false, link_type::kEthernet},
                      Variant{CaptureFormat::Pcap, false, true, link_type::kEthernet},
                      Variant{CaptureFormat::Pcap, true, true, link_type::kEthernet},
                      Variant{CaptureFormat::Pcap, false, false, link_type::kLinuxSll},
                      Variant{CaptureFormat::Pcap, false, false, link_type::kLinuxSll2},
                      Variant{CaptureFormat::Pcap, false, false, link_type::kRaw},
                      Variant{CaptureFormat::Pcap, true, false, link_type::kNull},
                      Variant{CaptureFormat::PcapNg, false, false, link_type::kEthernet},
                      Variant{CaptureFormat::PcapNg, true, false, link_type::kEthernet},
                      Variant{CaptureFormat::PcapNg, false, true, link_type::kLinuxSll},
                      Variant{CaptureFormat::PcapNg, true, true, link_type::kRaw}));

TEST(PcapReader, FileStreamAndMemoryReadersAgree) {
  const test::TempDir dir;
  PcapWriterOptions o;
  o.format = CaptureFormat::PcapNg;
  const std::string bytes = write_capture(o, 4);
  const auto path = dir / "c.pcapng";
  std::ofstream(path, std::ios::binary) << bytes;
  EXPECT_TRUE(is_capture_file(path));
  PcapReader f(path);
  EXPECT_EQ(f.size(), bytes.size());
  expect_capture(f, 4, false);
  std::istringstream in(bytes);
  PcapReader s(in, "stream");
  EXPECT_EQ(s.size(), 0u);  // unknown for a stream
  expect_capture(s, 4, false);
}

// ---- files assembled by hand, byte by byte, from the specifications

void be32(Bytes& b, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) b.push_back(std::uint8_t(v >> (8 * i)));
}
void be16(Bytes& b, std::uint16_t v) { b.push_back(std::uint8_t(v >> 8)), b.push_back(std::uint8_t(v)); }
void le32(Bytes& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(v >> (8 * i)));
}
void le16(Bytes& b, std::uint16_t v) { b.push_back(std::uint8_t(v)), b.push_back(std::uint8_t(v >> 8)); }

// An Ethernet + IPv4 + UDP frame (checksums 0: the reader does not check them).
Bytes udp_frame(std::uint16_t dport, const Bytes& payload, std::uint16_t ethertype = 0x0800, std::uint8_t proto = 17,
                std::uint16_t frag = 0x4000) {
  Bytes f = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  be16(f, ethertype);
  f.push_back(0x45);
  f.push_back(0);
  be16(f, static_cast<std::uint16_t>(28 + payload.size()));
  be16(f, 1);
  be16(f, frag);
  f.push_back(64);
  f.push_back(proto);
  be16(f, 0);
  for (std::uint8_t x : {10, 0, 0, 1, 10, 0, 0, 2}) f.push_back(x);
  be16(f, 5000);
  be16(f, dport);
  be16(f, static_cast<std::uint16_t>(8 + payload.size()));
  be16(f, 0);
  f.insert(f.end(), payload.begin(), payload.end());
  return f;
}

TEST(PcapReader, HandBuiltBigEndianNanosecondPcap) {
  Bytes b;
  be32(b, 0xa1b23c4d);  // nanosecond magic, written big-endian
  be16(b, 2), be16(b, 4), be32(b, 0), be32(b, 0), be32(b, 65535), be32(b, 1);
  const Bytes frame = udp_frame(2368, payload_of(30, 1));
  be32(b, 1700000000), be32(b, 123456789), be32(b, static_cast<std::uint32_t>(frame.size())),
      be32(b, static_cast<std::uint32_t>(frame.size()));
  b.insert(b.end(), frame.begin(), frame.end());
  PcapReader r(b);
  EXPECT_TRUE(r.big_endian());
  EXPECT_TRUE(r.nanosecond());
  UdpDatagram d;
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_NEAR(d.timestamp, 1700000000.123456789, 1e-6);
  EXPECT_EQ(d.dst_port, 2368);
  EXPECT_EQ(d.src_port, 5000);
  EXPECT_EQ(d.payload.size(), 30u);
  EXPECT_EQ((std::array<std::uint8_t, 4>{10, 0, 0, 2}), d.dst_ip);
  EXPECT_FALSE(r.next_udp(d));
}

// pcapng: section header, a name-resolution block (skipped), an interface
// with if_tsresol = 9 and if_tsoffset, an Enhanced and a Simple Packet Block,
// then a second, big-endian section with its own interface.
TEST(PcapReader, HandBuiltPcapngWithTwoSectionsAndSkippedBlocks) {
  Bytes b;
  const auto block = [&](std::uint32_t type, const Bytes& body, bool big) {
    const auto total = static_cast<std::uint32_t>(12 + body.size());
    big ? be32(b, type) : le32(b, type);
    big ? be32(b, total) : le32(b, total);
    b.insert(b.end(), body.begin(), body.end());
    big ? be32(b, total) : le32(b, total);
  };
  Bytes shb;
  le32(shb, 0x1A2B3C4D), le16(shb, 1), le16(shb, 0);
  for (int i = 0; i < 8; ++i) shb.push_back(0xFF);
  block(0x0A0D0D0A, shb, false);
  block(4, Bytes(8, 0), false);  // NRB: skipped
  Bytes idb;
  le16(idb, 1), le16(idb, 0), le32(idb, 262144);
  le16(idb, 9), le16(idb, 1), idb.insert(idb.end(), {9, 0, 0, 0});  // if_tsresol: ns
  le16(idb, 14), le16(idb, 8), le32(idb, 100), le32(idb, 0);       // if_tsoffset: +100 s
  le16(idb, 0), le16(idb, 0);
  block(1, idb, false);
  const Bytes f1 = udp_frame(2368, payload_of(41, 3));  // 41: padding needed
  Bytes epb;
  const std::uint64_t ns = 1700000000ull * 1000000000ull + 5;
  le32(epb, 0), le32(epb, std::uint32_t(ns >> 32)), le32(epb, std::uint32_t(ns)),
      le32(epb, static_cast<std::uint32_t>(f1.size())), le32(epb, static_cast<std::uint32_t>(f1.size()));
  epb.insert(epb.end(), f1.begin(), f1.end());
  while (epb.size() % 4) epb.push_back(0);
  block(6, epb, false);
  const Bytes f2 = udp_frame(8308, payload_of(20, 4));
  Bytes spb;
  le32(spb, static_cast<std::uint32_t>(f2.size()));
  spb.insert(spb.end(), f2.begin(), f2.end());
  while (spb.size() % 4) spb.push_back(0);
  block(3, spb, false);
  // Second section, big-endian, microsecond interface (no if_tsresol).
  Bytes shb2;
  be32(shb2, 0x1A2B3C4D), be16(shb2, 1), be16(shb2, 0);
  for (int i = 0; i < 8; ++i) shb2.push_back(0xFF);
  block(0x0A0D0D0A, shb2, true);
  Bytes idb2;
  be16(idb2, 1), be16(idb2, 0), be32(idb2, 0);
  block(1, idb2, true);
  block(5, Bytes(16, 0), true);  // interface statistics: skipped
  Bytes epb2;
  const std::uint64_t us = 1700000001ull * 1000000ull + 250000;
  be32(epb2, 0), be32(epb2, std::uint32_t(us >> 32)), be32(epb2, std::uint32_t(us)),
      be32(epb2, static_cast<std::uint32_t>(f1.size())), be32(epb2, static_cast<std::uint32_t>(f1.size()));
  epb2.insert(epb2.end(), f1.begin(), f1.end());
  while (epb2.size() % 4) epb2.push_back(0);
  block(6, epb2, true);

  PcapReader r(b);
  EXPECT_EQ(r.format(), CaptureFormat::PcapNg);
  EXPECT_FALSE(r.big_endian());
  UdpDatagram d;
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_NEAR(d.timestamp, 1700000100.000000005, 1e-6);
  EXPECT_EQ(d.payload.size(), 41u);
  EXPECT_EQ(d.payload[40], payload_of(41, 3)[40]);
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_EQ(d.dst_port, 8308);
  EXPECT_EQ(d.payload.size(), 20u);
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_NEAR(d.timestamp, 1700000001.25, 1e-6);
  EXPECT_EQ(d.payload.size(), 41u);
  EXPECT_FALSE(r.next_udp(d));
  EXPECT_EQ(r.stats().sections, 2u);
  EXPECT_EQ(r.stats().skipped_blocks, 2u);
  EXPECT_EQ(r.stats().packets, 3u);
  EXPECT_TRUE(r.stats().stop_reason.empty());
}

TEST(PcapReader, OtherTrafficIsSkippedAndCountedByReason) {
  std::ostringstream out;
  PcapWriter w(out);
  const Bytes pl = payload_of(16, 9);
  w.write_packet(1.0, udp_frame(2368, pl));                          // UDP
  w.write_packet(1.0, udp_frame(2368, pl, 0x0806));                  // ARP ethertype
  w.write_packet(1.0, udp_frame(2368, pl, 0x86DD));                  // IPv6 ethertype
  w.write_packet(1.0, udp_frame(2368, pl, 0x0800, 6));               // TCP
  w.write_packet(1.0, udp_frame(2368, pl, 0x0800, 17, 0x2000));      // first fragment
  w.write_packet(1.0, udp_frame(2368, pl, 0x0800, 17, 0x0010));      // later fragment
  Bytes cut = udp_frame(2368, pl);
  cut.erase(cut.end() - 5, cut.end());
  w.write_packet(1.0, cut, static_cast<std::uint32_t>(cut.size() + 5));  // snap length cut
  Bytes bad_ihl = udp_frame(2368, pl);
  bad_ihl[14] = 0x43;
  w.write_packet(1.0, bad_ihl);  // IHL 3
  Bytes bad_len = udp_frame(2368, pl);
  bad_len[14 + 20 + 4] = 0xFF;  // UDP length beyond the IP packet
  w.write_packet(1.0, bad_len);
  Bytes vlan = udp_frame(2369, pl);
  const Bytes tag = {0x81, 0x00, 0x00, 0x05};
  vlan.insert(vlan.begin() + 12, tag.begin(), tag.end());
  w.write_packet(1.0, vlan);  // 802.1Q-tagged UDP
  w.write_packet(1.0, Bytes(10, 0));  // runt Ethernet frame
  const std::string bytes = out.str();
  PcapReader r(as_bytes(bytes));
  UdpDatagram d;
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_EQ(d.dst_port, 2368);
  ASSERT_TRUE(r.next_udp(d));
  EXPECT_EQ(d.dst_port, 2369);
  EXPECT_EQ(d.payload.size(), 16u);
  EXPECT_FALSE(r.next_udp(d));
  const PcapStats& s = r.stats();
  EXPECT_EQ(s.packets, 11u);
  EXPECT_EQ(s.udp, 2u);
  EXPECT_EQ(s.not_ipv4, 2u);
  EXPECT_EQ(s.not_udp, 1u);
  EXPECT_EQ(s.fragments, 2u);
  EXPECT_EQ(s.truncated, 2u);
  EXPECT_EQ(s.malformed, 2u);
  EXPECT_EQ(s.packets, s.udp + s.unsupported_link + s.not_ipv4 + s.not_udp + s.fragments + s.truncated + s.malformed);
}

TEST(PcapReader, UnsupportedLinkTypeIsCounted) {
  PcapWriterOptions o;
  std::ostringstream out;
  { PcapWriter w(out, o); w.write_udp(1.0, kSrc, kDst, payload_of(8, 0)); }
  std::string bytes = out.str();
  bytes[20] = static_cast<char>(105);  // LINKTYPE_IEEE802_11
  PcapReader r(as_bytes(bytes));
  UdpDatagram d;
  EXPECT_FALSE(r.next_udp(d));
  EXPECT_EQ(r.stats().unsupported_link, 1u);
  EXPECT_EQ(r.link_type(), 105u);
}

TEST(PcapReader, TruncatedLastRecordEndsTheStreamQuietly) {
  for (const CaptureFormat format : {CaptureFormat::Pcap, CaptureFormat::PcapNg}) {
    PcapWriterOptions o;
    o.format = format;
    const std::string full = write_capture(o, 5);
    const std::string four = write_capture(o, 4);
    // Every cut inside the fifth record gives the four complete ones and a
    // truncated-record count of 1; the exact end of a record gives none.
    for (std::size_t cut = four.size(); cut <= full.size(); ++cut) {
      const std::string part = full.substr(0, cut);
      PcapReader r(as_bytes(part));
      UdpDatagram d;
      int n = 0;
      while (r.next_udp(d)) ++n;
      const bool whole = cut == four.size() || cut == full.size();
      EXPECT_EQ(n, cut == full.size() ? 5 : 4) << cut;
      EXPECT_EQ(r.stats().truncated_records, whole ? 0u : 1u) << cut;
      EXPECT_TRUE(r.stats().stop_reason.empty());
      // A stream (size unknown) behaves the same.
      std::istringstream in(part);
      PcapReader s(in);
      int m = 0;
      while (s.next_udp(d)) ++m;
      EXPECT_EQ(m, n);
      EXPECT_EQ(s.stats().truncated_records, r.stats().truncated_records);
    }
  }
}

TEST(PcapReader, CorruptRecordLengthStopsWithAReason) {
  std::string bytes = write_capture({}, 5);
  // The third record's header: 24 + two records of 16 + (14 + 28 + payload).
  std::size_t off = 24;
  for (int i = 0; i < 2; ++i) off += 16 + 14 + 28 + 100 + 50 * static_cast<std::size_t>(i);
  for (int k = 0; k < 4; ++k) bytes[off + 8 + static_cast<std::size_t>(k)] = '\xFF';
  PcapReader r(as_bytes(bytes));
  UdpDatagram d;
  int n = 0;
  while (r.next_udp(d)) ++n;
  EXPECT_EQ(n, 2);
  EXPECT_NE(r.stats().stop_reason.find("corrupt record header"), std::string::npos) << r.stats().stop_reason;
  EXPECT_NE(r.stats().stop_reason.find("byte " + std::to_string(off)), std::string::npos) << r.stats().stop_reason;
}

TEST(PcapReader, CorruptPcapngBlockLengthStopsWithAReason) {
  PcapWriterOptions o;
  o.format = CaptureFormat::PcapNg;
  std::string bytes = write_capture(o, 3);
  // First EPB after SHB (28) and IDB (32): make its trailing length differ.
  const std::size_t epb = 60;
  const std::uint32_t total = static_cast<std::uint8_t>(bytes[epb + 4]) | static_cast<std::uint8_t>(bytes[epb + 5]) << 8;
  bytes[epb + total - 4] = 1;
  PcapReader r(as_bytes(bytes));
  UdpDatagram d;
  EXPECT_FALSE(r.next_udp(d));
  EXPECT_NE(r.stats().stop_reason.find("trailing block length"), std::string::npos) << r.stats().stop_reason;
  // An impossible length (not a multiple of 4).
  std::string b2 = write_capture(o, 3);
  b2[epb + 4] = 13;
  PcapReader r2(as_bytes(b2));
  EXPECT_FALSE(r2.next_udp(d));
  EXPECT_NE(r2.stats().stop_reason.find("impossible length"), std::string::npos) << r2.stats().stop_reason;
}

TEST(PcapReader, NotACaptureThrowsAClearMessage) {
  const auto expect_format_error = [](const std::string& bytes, const std::string& needle) {
    try {
      PcapReader r(as_bytes(bytes), "x.pcap");
      ADD_FAILURE() << "no error for " << needle;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("x.pcap"), std::string::npos) << e.what();
    }
  };
  expect_format_error("", "empty");
  expect_format_error("ab", "only 2 bytes");
  expect_format_error("# .PCD v0.7 - Point Cloud Data\n", "looks like a PCD");
  expect_format_error("ply\nformat ascii 1.0\n", "not a pcap or pcapng capture: starts with bytes 70 6c 79 0a");
  std::string header = write_capture({}, 1).substr(0, 10);
  expect_format_error(header, "header cut short");
  std::string v3 = write_capture({}, 1);
  v3[4] = 3;
  expect_format_error(v3, "unsupported pcap version 3");
  PcapWriterOptions o;
  o.format = CaptureFormat::PcapNg;
  std::string ng = write_capture(o, 1);
  ng[8] = 0;  // byte-order magic
  expect_format_error(ng, "byte-order magic");
  EXPECT_THROW(PcapReader(std::filesystem::path("/nonexistent/x.pcap")), IoError);
  EXPECT_FALSE(is_capture_file(test::data_path("lidar/251370668.pcd")));
}

// Random corruption: bytes flipped, inserted and removed anywhere. The reader
// may reject the header (FormatError) but otherwise reads to the end without
// throwing, and never claims more packets than there are records' worth of bytes.
TEST(PcapReader, RandomCorruptionNeverCrashesOrThrowsPastTheHeader) {
  std::mt19937 rng(7);
  for (const CaptureFormat format : {CaptureFormat::Pcap, CaptureFormat::PcapNg}) {
    PcapWriterOptions o;
    o.format = format;
    const std::string clean = write_capture(o, 6);
    for (int trial = 0; trial < 400; ++trial) {
      std::string b = clean;
      const int edits = 1 + static_cast<int>(rng() % 8);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng() % b.size();
        switch (rng() % 3) {
          case 0: b[at] = static_cast<char>(rng()); break;
          case 1: b.insert(at, 1, static_cast<char>(rng())); break;
          default: b.erase(at, 1); break;
        }
      }
      try {
        PcapReader r(as_bytes(b));
        UdpDatagram d;
        std::uint64_t n = 0;
        while (r.next_udp(d)) {
          ++n;
          ASSERT_LE(d.payload.size(), b.size());
        }
        EXPECT_LE(r.stats().packets * 12, b.size());
        EXPECT_LE(r.stats().bytes, b.size());
      } catch (const FormatError&) {
      }
    }
  }
}

TEST(PcapWriter, BadOptionsAndPacketsThrow) {
  PcapWriterOptions o;
  o.snap_length = 0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = {};
  o.link_type = 105;
  EXPECT_THROW(o.validate(), InvalidArgument);
  std::ostringstream out;
  PcapWriter w(out);
  EXPECT_THROW(w.write_packet(-1.0, Bytes(4)), InvalidArgument);
  EXPECT_THROW(w.write_udp(1.0, kSrc, kDst, Bytes(70000)), InvalidArgument);
}

}  // namespace
}  // namespace svkit
