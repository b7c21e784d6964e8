// Software renderer and PNG writer (svkit/render.h). No image library: the
// PNG's zlib stream is svkit's own fixed-Huffman deflate with LZ77 matching,
// CRC-32 and Adler-32, so readers need nothing but a standard PNG decoder.
#include "svkit/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <ostream>
#include <string>

#include <Eigen/Geometry>

#include "core/json_internal.h"
#include "svkit/error.h"
#include "svkit/io.h"

namespace svkit {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// ---- camera ------------------------------------------------------------------

struct View {
  Eigen::Vector3d eye, right, up, forward;
  bool ortho = false;
  double focal = 1.0;  // perspective: pixels per unit of x / z
  double scale = 1.0;  // orthographic: pixels per world unit
  double near = 1e-6;  // camera-space depth of the near plane
  double cx = 0.0, cy = 0.0;

  [[nodiscard]] Eigen::Vector3d to_camera(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d v = p - eye;
    return {v.dot(right), v.dot(up), v.dot(forward)};
  }
  /// Screen x, y [px] of a camera-space point with z >= near.
  [[nodiscard]] Eigen::Vector2d to_screen(const Eigen::Vector3d& c) const {
    if (ortho) return {cx + c.x() * scale, cy - c.y() * scale};
    return {cx + c.x() / c.z() * focal, cy - c.y() / c.z() * focal};
  }
};

struct ClipVertex {
  Eigen::Vector3d cam;
  Eigen::Vector3f color;
};

/// Sutherland-Hodgman against z >= near. Output vertices made by the cut get
/// z == near exactly, which marks the cut edge (not drawn in the wireframe).
int clip_near(const std::array<ClipVertex, 3>& in, double near, std::array<ClipVertex, 4>& out) {
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVertex& a = in[i];
    const ClipVertex& b = in[(i + 1) % 3];
    const bool a_in = a.cam.z() >= near, b_in = b.cam.z() >= near;
    if (a_in) out[n++] = a;
    if (a_in != b_in) {
      const double t = (near - a.cam.z()) / (b.cam.z() - a.cam.z());
      ClipVertex c;
      c.cam = a.cam + t * (b.cam - a.cam);
      c.cam.z() = near;
      c.color = a.color + static_cast<float>(t) * (b.color - a.color);
      out[n++] = c;
    }
  }
  return n;
}

struct Buffers {
  int w = 0, h = 0;
  std::vector<float> depth;          // camera-space z, +inf = empty
  std::vector<std::uint8_t> rgb;
  Buffers(int w_, int h_, Rgb bg) : w(w_), h(h_) {
    const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    depth.assign(n, std::numeric_limits<float>::infinity());
    rgb.resize(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      rgb[3 * i] = bg.r;
      rgb[3 * i + 1] = bg.g;
      rgb[3 * i + 2] = bg.b;
    }
  }
};

std::uint8_t to_byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

struct ScreenVertex {
  Eigen::Vector2d s;    // pixels
  double w;             // perspective: 1 / z; orthographic: 1
  double z;             // camera-space depth
  Eigen::Vector3f color;
};

/// Fills one screen triangle. `wire_edge[i]` says whether edge (i+1, i+2) is a
/// mesh edge to darken.
void raster_triangle(Buffers& buf, const std::array<ScreenVertex, 3>& v, bool ortho, bool nearest, float shade,
                     const std::array<bool, 3>& wire_edge, double wire_px, const Eigen::Vector3f& wire_color) {
  const double area = (v[1].s - v[0].s).x() * (v[2].s - v[0].s).y() - (v[1].s - v[0].s).y() * (v[2].s - v[0].s).x();
  if (!(std::abs(area) > 0.0) || !std::isfinite(area)) return;
  const double min_x = std::min({v[0].s.x(), v[1].s.x(), v[2].s.x()});
  const double max_x = std::max({v[0].s.x(), v[1].s.x(), v[2].s.x()});
  const double min_y = std::min({v[0].s.y(), v[1].s.y(), v[2].s.y()});
  const double max_y = std::max({v[0].s.y(), v[1].s.y(), v[2].s.y()});
  const int x0 = std::max(0, static_cast<int>(std::floor(min_x - 0.5)));
  const int x1 = std::min(buf.w - 1, static_cast<int>(std::ceil(max_x - 0.5)));
  const int y0 = std::max(0, static_cast<int>(std::floor(min_y - 0.5)));
  const int y1 = std::min(buf.h - 1, static_cast<int>(std::ceil(max_y - 0.5)));
  if (x0 > x1 || y0 > y1) return;
  std::array<double, 3> edge_len{};
  for (int i = 0; i < 3; ++i) edge_len[i] = (v[(i + 2) % 3].s - v[(i + 1) % 3].s).norm();
  const bool any_wire = wire_edge[0] || wire_edge[1] || wire_edge[2];
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      std::array<double, 3> e{};
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector2d& a = v[(i + 1) % 3].s;
        const Eigen::Vector2d& b = v[(i + 2) % 3].s;
        e[i] = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
      }
      // Inside when all edge functions have the sign of the area (two-sided).
      if (area > 0 ? (e[0] < 0 || e[1] < 0 || e[2] < 0) : (e[0] > 0 || e[1] > 0 || e[2] > 0)) continue;
      const double b0 = e[0] / area, b1 = e[1] / area, b2 = e[2] / area;
      double z, c0, c1, c2;
      if (ortho) {
        z = b0 * v[0].z + b1 * v[1].z + b2 * v[2].z;
        c0 = b0;
        c1 = b1;
        c2 = b2;
      } else {  // perspective-correct: interpolate 1/z and attribute/z
        const double w = b0 * v[0].w + b1 * v[1].w + b2 * v[2].w;
        if (!(w > 0.0)) continue;
        z = 1.0 / w;
        c0 = b0 * v[0].w * z;
        c1 = b1 * v[1].w * z;
        c2 = b2 * v[2].w * z;
      }
      const std::size_t idx = static_cast<std::size_t>(y) * static_cast<std::size_t>(buf.w) + static_cast<std::size_t>(x);
      if (!(static_cast<float>(z) < buf.depth[idx])) continue;
      buf.depth[idx] = static_cast<float>(z);
      Eigen::Vector3f col = nearest ? v[c0 >= c1 && c0 >= c2 ? 0 : c1 >= c2 ? 1 : 2].color
                                    : static_cast<float>(c0) * v[0].color + static_cast<float>(c1) * v[1].color +
                                          static_cast<float>(c2) * v[2].color;
      col *= shade;
      if (any_wire) {
        double dmin = std::numeric_limits<double>::infinity();
        for (int i = 0; i < 3; ++i)
          if (wire_edge[i] && edge_len[i] > 0) dmin = std::min(dmin, std::abs(e[i]) / edge_len[i]);
        if (dmin < wire_px) {
          const float t = static_cast<float>(std::clamp(1.0 - dmin / wire_px, 0.0, 1.0)) * 0.85f;
          col = (1.0f - t) * col + t * wire_color;
        }
      }
      buf.rgb[3 * idx] = to_byte(col.x());
      buf.rgb[3 * idx + 1] = to_byte(col.y());
      buf.rgb[3 * idx + 2] = to_byte(col.z());
    }
  }
}

Eigen::Vector3f to_vec(Rgb c) { return {float(c.r), float(c.g), float(c.b)}; }

// ---- PNG / zlib / deflate --------------------------------------------------

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0) {
  static const auto table = make_crc_table();
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

std::uint32_t adler32(const std::vector<std::uint8_t>& data) {
  constexpr std::uint32_t kMod = 65521;
  std::uint32_t a = 1, b = 0;
  std::size_t i = 0;
  while (i < data.size()) {
    const std::size_t end = std::min(data.size(), i + 5552);  // no overflow before the modulo
    for (; i < end; ++i) {
      a += data[i];
      b += a;
    }
    a %= kMod;
    b %= kMod;
  }
  return (b << 16) | a;
}

class BitWriter {
 public:
  explicit BitWriter(std::string& out) : out_(out) {}
  void put(std::uint32_t bits, int count) {  // LSB first
    acc_ |= static_cast<std::uint64_t>(bits) << n_;
    n_ += count;
    while (n_ >= 8) {
      out_.push_back(static_cast<char>(acc_ & 0xFFu));
      acc_ >>= 8;
      n_ -= 8;
    }
  }
  void flush() {
    if (n_ > 0) out_.push_back(static_cast<char>(acc_ & 0xFFu));
    acc_ = 0;
    n_ = 0;
  }

 private:
  std::string& out_;
  std::uint64_t acc_ = 0;
  int n_ = 0;
};

std::uint32_t reverse_bits(std::uint32_t code, int len) {
  std::uint32_t r = 0;
  for (int i = 0; i < len; ++i) r |= ((code >> i) & 1u) << (len - 1 - i);
  return r;
}

struct HuffCode {
  std::uint32_t bits = 0;  // already bit-reversed, ready for BitWriter::put
  int len = 0;
};

// RFC 1951, 3.2.5-3.2.6.
constexpr std::array<int, 29> kLengthBase = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                             31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr std::array<int, 29> kLengthExtra = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                              2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr std::array<int, 30> kDistBase = {1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
                                           193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr std::array<int, 30> kDistExtra = {0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6,
                                            6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

struct FixedTables {
  std::array<HuffCode, 288> lit;
  std::array<HuffCode, 30> dist;
  std::array<std::uint8_t, 259> length_index;  // length 3..258 -> index into kLengthBase
  FixedTables() {
    for (int s = 0; s < 288; ++s) {
      std::uint32_t code;
      int len;
      if (s < 144) {
        code = 0x30u + static_cast<std::uint32_t>(s);
        len = 8;
      } else if (s < 256) {
        code = 0x190u + static_cast<std::uint32_t>(s - 144);
        len = 9;
      } else if (s < 280) {
        code = static_cast<std::uint32_t>(s - 256);
        len = 7;
      } else {
        code = 0xC0u + static_cast<std::uint32_t>(s - 280);
        len = 8;
      }
      lit[static_cast<std::size_t>(s)] = {reverse_bits(code, len), len};
    }
    for (int d = 0; d < 30; ++d) dist[static_cast<std::size_t>(d)] = {reverse_bits(static_cast<std::uint32_t>(d), 5), 5};
    for (int l = 3; l <= 258; ++l) {
      int i = 28;
      while (kLengthBase[static_cast<std::size_t>(i)] > l) --i;
      length_index[static_cast<std::size_t>(l)] = static_cast<std::uint8_t>(i);
    }
  }
};

/// One final fixed-Huffman deflate block with greedy LZ77 (32 KiB window,
/// hash chains of bounded length).
void deflate_fixed(const std::vector<std::uint8_t>& data, std::string& out) {
  static const FixedTables tables;
  constexpr int kWindow = 32768, kMaxLen = 258, kMinLen = 3, kMaxChain = 48;
  constexpr std::uint32_t kHashBits = 15, kHashSize = 1u << kHashBits;
  BitWriter bw(out);
  bw.put(1, 1);  // BFINAL
  bw.put(1, 2);  // BTYPE = 01, fixed Huffman
  const auto put_sym = [&](int s) { bw.put(tables.lit[static_cast<std::size_t>(s)].bits, tables.lit[static_cast<std::size_t>(s)].len); };
  const std::size_t n = data.size();
  std::vector<std::int32_t> head(kHashSize, -1), prev(kWindow, -1);
  const auto hash_at = [&](std::size_t i) {
    const std::uint32_t v = (std::uint32_t{data[i]} << 16) | (std::uint32_t{data[i + 1]} << 8) | data[i + 2];
    return (v * 2654435761u) >> (32 - kHashBits);
  };
  const auto insert = [&](std::size_t i) {
    if (i + kMinLen > n) return;
    const auto h = hash_at(i);
    prev[i & (kWindow - 1)] = head[h];
    head[h] = static_cast<std::int32_t>(i);
  };
  std::size_t i = 0;
  while (i < n) {
    int best_len = 0, best_dist = 0;
    if (i + kMinLen <= n) {
      const int max_len = static_cast<int>(std::min<std::size_t>(kMaxLen, n - i));
      std::int32_t cand = head[hash_at(i)];
      for (int chain = 0; cand >= 0 && chain < kMaxChain; ++chain) {
        const auto c = static_cast<std::size_t>(cand);
        if (i - c > static_cast<std::size_t>(kWindow)) break;
        if (data[c + static_cast<std::size_t>(best_len)] == data[i + static_cast<std::size_t>(best_len)]) {
          int len = 0;
          while (len < max_len && data[c + static_cast<std::size_t>(len)] == data[i + static_cast<std::size_t>(len)]) ++len;
          if (len > best_len) {
            best_len = len;
            best_dist = static_cast<int>(i - c);
            if (len == max_len) break;
          }
        }
        cand = prev[c & (kWindow - 1)];
      }
    }
    if (best_len >= kMinLen) {
      const int li = tables.length_index[static_cast<std::size_t>(best_len)];
      put_sym(257 + li);
      if (kLengthExtra[static_cast<std::size_t>(li)])
        bw.put(static_cast<std::uint32_t>(best_len - kLengthBase[static_cast<std::size_t>(li)]), kLengthExtra[static_cast<std::size_t>(li)]);
      int di = 29;
      while (kDistBase[static_cast<std::size_t>(di)] > best_dist) --di;
      bw.put(tables.dist[static_cast<std::size_t>(di)].bits, 5);
      if (kDistExtra[static_cast<std::size_t>(di)])
        bw.put(static_cast<std::uint32_t>(best_dist - kDistBase[static_cast<std::size_t>(di)]), kDistExtra[static_cast<std::size_t>(di)]);
      for (int k = 0; k < best_len; ++k) insert(i + static_cast<std::size_t>(k));
      i += static_cast<std::size_t>(best_len);
    } else {
      put_sym(data[i]);
      insert(i);
      ++i;
    }
  }
  put_sym(256);  // end of block
  bw.flush();
}

void put_be32(std::string& s, std::uint32_t v) {
  s.push_back(static_cast<char>((v >> 24) & 0xFFu));
  s.push_back(static_cast<char>((v >> 16) & 0xFFu));
  s.push_back(static_cast<char>((v >> 8) & 0xFFu));
  s.push_back(static_cast<char>(v & 0xFFu));
}

void put_chunk(std::string& png, const char type[4], const std::string& data) {
  put_be32(png, static_cast<std::uint32_t>(data.size()));
  std::string body(type, 4);
  body += data;
  png += body;
  put_be32(png, crc32(reinterpret_cast<const std::uint8_t*>(body.data()), body.size()));
}

std::uint8_t paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

}  // namespace

void RenderParams::validate() const {
  if (width < 1 || width > 16384 || height < 1 || height > 16384)
    throw InvalidArgument("image size must be 1..16384 px per side, got " + std::to_string(width) + " x " +
                          std::to_string(height));
  if (!(fov_deg > 0.0 && fov_deg < 170.0)) throw InvalidArgument("field of view must be in (0, 170) deg, got " + std::to_string(fov_deg));
  if (!(ortho_height >= 0.0) || !std::isfinite(ortho_height)) throw InvalidArgument("orthographic height must be >= 0");
  if (!(ambient >= 0.0 && ambient <= 1.0)) throw InvalidArgument("ambient must be in [0, 1], got " + std::to_string(ambient));
  if (!light.allFinite() || !up.allFinite() || up.norm() == 0.0) throw InvalidArgument("light and up must be finite, up non-zero");
  if ((eye && !eye->allFinite()) || (target && !target->allFinite())) throw InvalidArgument("camera eye and target must be finite");
  if (eye && target && (*eye - *target).norm() == 0.0) throw InvalidArgument("camera eye and target coincide");
  if (!(wire_width_px > 0.0)) throw InvalidArgument("wire width must be > 0 px");
  if (!(point_depth_bias >= -0.1 && point_depth_bias <= 0.1))
    throw InvalidArgument("point depth bias must be in [-0.1, 0.1], got " + std::to_string(point_depth_bias));
  if (point_size_px < 1 || point_size_px > 64)
    throw InvalidArgument("point size must be 1..64 px, got " + std::to_string(point_size_px));
  if (supersample < 1 || supersample > 4) throw InvalidArgument("supersample must be 1..4, got " + std::to_string(supersample));
  if (sensor && !sensor->allFinite()) throw InvalidArgument("sensor position must be finite");
  if (!(lidar_min_extent > 0.0) || !std::isfinite(lidar_min_extent))
    throw InvalidArgument("LiDAR minimum extent must be > 0, got " + std::to_string(lidar_min_extent));
  if (!(lidar_view > 0.0) || !std::isfinite(lidar_view))
    throw InvalidArgument("LiDAR view must be > 0, got " + std::to_string(lidar_view));
}

std::string RenderParams::to_json() const {
  return detail::json_text({
      {"width", width}, {"height", height}, {"eye", detail::json_value(eye)}, {"target", detail::json_value(target)},
      {"sensor", detail::json_value(sensor)}, {"lidar_min_extent", lidar_min_extent}, {"lidar_view", lidar_view},
      {"up", detail::json_value(up)}, {"fov_deg", fov_deg}, {"orthographic", orthographic},
      {"ortho_height", ortho_height}, {"background", detail::json_value(background)},
      {"mesh_color", detail::json_value(mesh_color)}, {"ambient", ambient}, {"light", detail::json_value(light)},
      {"nearest_vertex_color", nearest_vertex_color}, {"wireframe", wireframe}, {"wire_color", detail::json_value(wire_color)}, {"wire_width_px", wire_width_px},
      {"point_color", detail::json_value(point_color)}, {"point_size_px", point_size_px}, {"point_depth_bias", point_depth_bias}, {"supersample", supersample}});
}

namespace {

/// The default direction (50 deg down, from the south-west) at the nearest
/// distance from `target` at which all of `fit` is inside both fields of view.
RenderCamera fit_camera(const Eigen::Vector3d& target, std::span<const Eigen::Vector3d> fit, const RenderParams& params) {
  RenderCamera cam;
  cam.target = target;
  constexpr double kElevationDeg = 50.0, kAzimuthDeg = -120.0;  // from the south-west, looking down
  const double el = kElevationDeg * kDegToRad, az = kAzimuthDeg * kDegToRad;
  const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  // Camera basis as render_mesh builds it (forward = -dir).
  Eigen::Vector3d up = params.up.norm() > 0 ? params.up.normalized() : Eigen::Vector3d::UnitZ();
  if (dir.cross(up).norm() < 1e-9) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d right = (-dir).cross(up).normalized(), cam_up = right.cross(-dir);
  // The nearest distance at which every point of `fit` is inside both fields of view.
  const double tan_v = std::tan(0.5 * params.fov_deg * kDegToRad);
  const double tan_h = tan_v * double(params.width) / double(params.height);
  double dist = 1e-9;
  for (const Eigen::Vector3d& p : fit) {
    const Eigen::Vector3d c = p - cam.target;
    dist = std::max({dist, c.dot(dir) + std::abs(c.dot(right)) / tan_h, c.dot(dir) + std::abs(c.dot(cam_up)) / tan_v});
  }
  dist *= 1.08;  // margin
  cam.eye = cam.target + dir * dist;
  return cam;
}

}  // namespace

RenderCamera default_camera(const BoundingBox& box, const RenderParams& params) {
  if (box.empty) {
    RenderCamera cam;
    cam.eye = Eigen::Vector3d(-1, -2, 2);
    return cam;
  }
  std::array<Eigen::Vector3d, 8> corners;
  for (int k = 0; k < 8; ++k)
    corners[static_cast<std::size_t>(k)] = {(k & 1) ? box.max.x() : box.min.x(), (k & 2) ? box.max.y() : box.min.y(),
                                            (k & 4) ? box.max.z() : box.min.z()};
  return fit_camera(0.5 * (box.min + box.max), corners, params);
}

RenderCamera default_camera(std::span<const Eigen::Vector3d> points, const RenderParams& params) {
  const BoundingBox box = bounding_box(points);
  const Eigen::Vector3d sensor = params.sensor.value_or(Eigen::Vector3d::Zero());
  const double half = 0.5 * params.lidar_view;
  const bool lidar = !box.empty && sensor.x() >= box.min.x() && sensor.x() <= box.max.x() && sensor.y() >= box.min.y() &&
                     sensor.y() <= box.max.y() && sensor.z() >= box.min.z() - half && sensor.z() <= box.max.z() + half &&
                     std::max(box.max.x() - box.min.x(), box.max.y() - box.min.y()) >= params.lidar_min_extent;
  if (!lidar) return default_camera(box, params);
  // The disc around the sensor, as high as the points over it reach.
  double zmin = sensor.z(), zmax = sensor.z();
  for (const auto& p : points)
    if ((p.head<2>() - sensor.head<2>()).squaredNorm() <= half * half) {
      zmin = std::min(zmin, p.z());
      zmax = std::max(zmax, p.z());
    }
  constexpr int kRim = 16;  // the disc's rim at both heights
  std::array<Eigen::Vector3d, 2 * kRim> rim;
  for (int k = 0; k < kRim; ++k) {
    const double a = 2.0 * std::numbers::pi * k / kRim;
    const Eigen::Vector3d r(sensor.x() + half * std::cos(a), sensor.y() + half * std::sin(a), zmin);
    rim[static_cast<std::size_t>(2 * k)] = r;
    rim[static_cast<std::size_t>(2 * k + 1)] = {r.x(), r.y(), zmax};
  }
  RenderCamera cam = fit_camera({sensor.x(), sensor.y(), 0.5 * (zmin + zmax)}, rim, params);
  cam.lidar_frame = true;
  return cam;
}

Image render_mesh(const TriangleMesh& mesh, const RenderParams& params, std::span<const Eigen::Vector3d> points,
                  std::span<const Rgb> point_colors, RenderCamera* camera_out) {
  params.validate();
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (auto v : mesh.faces[f])
      if (v >= nv) throw InvalidArgument("render: face " + std::to_string(f) + " has vertex index " + std::to_string(v) +
                                         " out of range (" + std::to_string(nv) + " vertices)");
  if (!point_colors.empty() && point_colors.size() != points.size())
    throw InvalidArgument("render: " + std::to_string(point_colors.size()) + " point colours for " +
                          std::to_string(points.size()) + " points");
  const bool vertex_colors = mesh.vertex_colors.size() == nv && nv > 0;

  // Camera: given, or the default view of what is drawn (face corners and points).
  BoundingBox box;
  RenderCamera cam;
  {
    std::vector<Eigen::Vector3d> drawn;
    drawn.reserve(3 * mesh.faces.size() + points.size());
    for (const auto& f : mesh.faces)
      for (auto v : f) drawn.push_back(mesh.vertices[v]);
    drawn.insert(drawn.end(), points.begin(), points.end());
    box = bounding_box(drawn);
    cam = default_camera(drawn, params);
  }
  const RenderCamera fallback = cam;
  if (params.target) cam.target = *params.target;
  if (params.eye) cam.eye = *params.eye;
  if (params.target && !params.eye)  // keep the default direction and distance around the given target
    cam.eye = *params.target + (fallback.eye - fallback.target);
  if (params.eye || params.target) cam.lidar_frame = false;
  if (camera_out) *camera_out = cam;

  const int ss = params.supersample;
  const int W = params.width * ss, H = params.height * ss;
  View view;
  view.eye = cam.eye;
  view.forward = (cam.target - cam.eye).normalized();
  Eigen::Vector3d up = params.up.normalized();
  if (view.forward.cross(up).norm() < 1e-9) up = std::abs(view.forward.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  view.right = view.forward.cross(up).normalized();
  view.up = view.right.cross(view.forward);
  view.cx = 0.5 * W;
  view.cy = 0.5 * H;
  const double dist = (cam.target - cam.eye).norm();
  view.near = std::max(1e-4 * dist, 1e-9);
  view.ortho = params.orthographic;
  if (view.ortho) {
    double h = params.ortho_height;
    if (h == 0.0) h = box.empty ? 2.0 : 1.05 * (box.max - box.min).norm();
    view.scale = H / h;
    view.near = -std::numeric_limits<double>::infinity();  // parallel view: nothing to clip
  } else {
    view.focal = 0.5 * H / std::tan(0.5 * params.fov_deg * kDegToRad);
  }
  Eigen::Vector3d light = params.light;
  if (light.norm() == 0.0) light = -view.forward + 0.8 * view.up - 0.5 * view.right;
  light.normalize();

  Buffers buf(W, H, params.background);
  const Eigen::Vector3f base = to_vec(params.mesh_color), wire = to_vec(params.wire_color);
  const double wire_px = params.wire_width_px * ss;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d& b = mesh.vertices[f[1]];
    const Eigen::Vector3d& c = mesh.vertices[f[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double nn = n.norm();
    if (!(nn > 0.0)) continue;
    const float shade = static_cast<float>(params.ambient + (1.0 - params.ambient) * std::abs(n.dot(light)) / nn);
    std::array<ClipVertex, 3> tri;
    for (int k = 0; k < 3; ++k) {
      tri[static_cast<std::size_t>(k)].cam = view.to_camera(mesh.vertices[f[static_cast<std::size_t>(k)]]);
      tri[static_cast<std::size_t>(k)].color = vertex_colors ? to_vec(mesh.vertex_colors[f[static_cast<std::size_t>(k)]]) : base;
    }
    std::array<ClipVertex, 4> poly;
    int m = 3;
    if (view.ortho) {
      std::copy(tri.begin(), tri.end(), poly.begin());
    } else {
      m = clip_near(tri, view.near, poly);
    }
    if (m < 3) continue;
    std::array<ScreenVertex, 4> sv;
    for (int k = 0; k < m; ++k) {
      const auto& p = poly[static_cast<std::size_t>(k)];
      sv[static_cast<std::size_t>(k)] = {view.to_screen(p.cam), view.ortho ? 1.0 : 1.0 / p.cam.z(), p.cam.z(), p.color};
    }
    // A polygon edge is a mesh edge unless the near-plane cut made it.
    const auto mesh_edge = [&](int i, int j) {
      return params.wireframe && !(!view.ortho && poly[static_cast<std::size_t>(i)].cam.z() == view.near &&
                                   poly[static_cast<std::size_t>(j)].cam.z() == view.near);
    };
    for (int k = 1; k + 1 < m; ++k) {
      // Fan triangle (0, k, k+1): edge opposite corner 0 is (k, k+1), opposite
      // corner 1 is (k+1, 0), opposite corner 2 is (0, k).
      const std::array<bool, 3> wire_edge = {mesh_edge(k, k + 1), k + 1 == m - 1 && mesh_edge(k + 1, 0),
                                             k == 1 && mesh_edge(0, k)};
      raster_triangle(buf, {sv[0], sv[static_cast<std::size_t>(k)], sv[static_cast<std::size_t>(k + 1)]}, view.ortho,
                      params.nearest_vertex_color, shade, wire_edge, wire_px, wire);
    }
  }

  // Points on top, depth-tested with a small bias so points on the surface show.
  const int half = (params.point_size_px * ss) / 2;
  const int side = params.point_size_px * ss;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d c = view.to_camera(points[i]);
    if (!view.ortho && c.z() < view.near) continue;
    const Eigen::Vector2d s = view.to_screen(c);
    if (!s.allFinite()) continue;
    const Rgb col = point_colors.empty() ? params.point_color : point_colors[i];
    const int x0 = static_cast<int>(std::floor(s.x())) - half, y0 = static_cast<int>(std::floor(s.y())) - half;
    const double bias = params.point_depth_bias * std::abs(c.z()) + 1e-9 * dist;
    for (int y = std::max(0, y0); y < std::min(H, y0 + side); ++y)
      for (int x = std::max(0, x0); x < std::min(W, x0 + side); ++x) {
        const std::size_t idx = static_cast<std::size_t>(y) * static_cast<std::size_t>(W) + static_cast<std::size_t>(x);
        if (!(c.z() <= double(buf.depth[idx]) + bias)) continue;
        buf.depth[idx] = static_cast<float>(std::min(double(buf.depth[idx]), c.z()));
        buf.rgb[3 * idx] = col.r;
        buf.rgb[3 * idx + 1] = col.g;
        buf.rgb[3 * idx + 2] = col.b;
      }
  }

  Image img;
  img.width = params.width;
  img.height = params.height;
  img.rgb.resize(3 * static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
  const int n = ss * ss;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int dy = 0; dy < ss; ++dy)
          for (int dx = 0; dx < ss; ++dx)
            sum += buf.rgb[3 * (static_cast<std::size_t>(y * ss + dy) * static_cast<std::size_t>(W) +
                                static_cast<std::size_t>(x * ss + dx)) +
                           static_cast<std::size_t>(ch)];
        img.rgb[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x)) +
                static_cast<std::size_t>(ch)] = static_cast<std::uint8_t>((sum + n / 2) / n);
      }
  return img;
}

std::string encode_png(const Image& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw InvalidArgument("PNG: image of " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                          " px needs " + std::to_string(3ull * std::size_t(std::max(image.width, 0)) * std::size_t(std::max(image.height, 0))) +
                          " bytes, has " + std::to_string(image.rgb.size()));
  const std::size_t stride = 3 * static_cast<std::size_t>(image.width);
  // Filtered scanlines: per row the filter with the smallest sum of |signed bytes|.
  std::vector<std::uint8_t> raw;
  raw.reserve((stride + 1) * static_cast<std::size_t>(image.height));
  std::array<std::vector<std::uint8_t>, 5> cand;
  for (auto& c : cand) c.resize(stride);
  const std::vector<std::uint8_t> zero_row(stride, 0);
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* row = image.rgb.data() + static_cast<std::size_t>(y) * stride;
    const std::uint8_t* above = y > 0 ? row - stride : zero_row.data();
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= 3 ? row[i - 3] : 0, b = above[i], c = i >= 3 ? above[i - 3] : 0;
      cand[0][i] = row[i];
      cand[1][i] = static_cast<std::uint8_t>(row[i] - a);
      cand[2][i] = static_cast<std::uint8_t>(row[i] - b);
      cand[3][i] = static_cast<std::uint8_t>(row[i] - ((a + b) >> 1));
      cand[4][i] = static_cast<std::uint8_t>(row[i] - paeth(a, b, c));
    }
    int best = 0;
    long long best_cost = std::numeric_limits<long long>::max();
    for (int f = 0; f < 5; ++f) {
      long long cost = 0;
      for (auto v : cand[static_cast<std::size_t>(f)]) cost += std::abs(static_cast<int>(static_cast<std::int8_t>(v)));
      if (cost < best_cost) {
        best_cost = cost;
        best = f;
      }
    }
    raw.push_back(static_cast<std::uint8_t>(best));
    raw.insert(raw.end(), cand[static_cast<std::size_t>(best)].begin(), cand[static_cast<std::size_t>(best)].end());
  }

  std::string z;
  z.push_back(static_cast<char>(0x78));  // deflate, 32 KiB window
  z.push_back(static_cast<char>(0x01));  // no dictionary, fastest; (0x78 * 256 + 0x01) % 31 == 0
  deflate_fixed(raw, z);
  put_be32(z, adler32(raw));

  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(image.width));
  put_be32(ihdr, static_cast<std::uint32_t>(image.height));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8 bit, RGB, deflate, adaptive filters, no interlace
  put_chunk(png, "IHDR", ihdr);
  constexpr std::size_t kIdatChunk = 1u << 18;
  for (std::size_t off = 0; off < z.size(); off += kIdatChunk) put_chunk(png, "IDAT", z.substr(off, kIdatChunk));
  put_chunk(png, "IEND", std::string());
  return png;
}

void write_png(const std::filesystem::path& path, const Image& image) {
  const std::string bytes = encode_png(image);
  write_atomically(path, [&](std::ostream& os) { os.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
}

}  // namespace svkit
