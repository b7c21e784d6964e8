// Velodyne laser calibration (velodyne.h): built-in HDL-32E / VLP-16 tables,
// the ROS driver's YAML format and Velodyne's XML db format. Both parsers are
// small, self-contained and bounded (input size, entries, nesting depth): they
// take untrusted text.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <numeric>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "core/json_internal.h"
#include "svkit/error.h"
#include "svkit/velodyne.h"

namespace svkit {
namespace {

// One object per laser, LaserCorrection's fields by name.
detail::Json lasers_json(const std::vector<LaserCorrection>& lasers) {
  detail::Json a = detail::Json::array();
  for (const LaserCorrection& l : lasers) {
    detail::Json j;
    j["laser_id"] = l.laser_id;
    j["elevation_deg"] = l.elevation_deg;
    j["azimuth_offset_deg"] = l.azimuth_offset_deg;
    j["distance_offset"] = l.distance_offset;
    j["vertical_offset"] = l.vertical_offset;
    j["horizontal_offset"] = l.horizontal_offset;
    a.push_back(std::move(j));
  }
  return a;
}


constexpr std::size_t kMaxCalibrationBytes = 16u * 1024u * 1024u;
constexpr std::size_t kMaxLaserEntries = 256;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.remove_suffix(1);
  return s;
}

std::string_view unquote(std::string_view s) {
  if (s.size() >= 2 && ((s.front() == '"' && s.back() == '"') || (s.front() == '\'' && s.back() == '\'')))
    return s.substr(1, s.size() - 2);
  return s;
}

bool to_double(std::string_view s, double& v) {
  s = unquote(trim(s));
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(v);
}

bool to_int(std::string_view s, long long& v) {
  s = unquote(trim(s));
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

std::string shown(std::string_view s) {
  std::string out(s.substr(0, 40));
  if (s.size() > 40) out += "...";
  return "'" + out + "'";
}

// Fields of one laser as read, with the line (YAML) or item number (XML) for messages.
struct RawLaser {
  std::map<std::string, std::string, std::less<>> kv;
  std::size_t where = 0;
};

// Builds the calibration from raw entries; `angles_rad` (YAML) or degrees
// (XML), `length_scale` to metres.
VelodyneCalibration build(const std::vector<RawLaser>& raw, const std::string& name, const char* where_word,
                          bool angles_rad, double length_scale, const char* id_key, const char* vert_key,
                          const char* rot_key, const char* dist_key, const char* voff_key, const char* hoff_key) {
  VelodyneCalibration c;
  std::vector<LaserCorrection> lasers;
  for (const RawLaser& r : raw) {
    const auto fail = [&](const std::string& what) -> void {
      throw FormatError(name + ": " + where_word + " " + std::to_string(r.where) + ": " + what);
    };
    LaserCorrection l;
    long long id = 0;
    const auto it = r.kv.find(id_key);
    if (it == r.kv.end()) fail(std::string("laser entry without ") + id_key);
    if (!to_int(it->second, id) || id < 0 || id >= static_cast<long long>(kMaxLaserEntries))
      fail(std::string(id_key) + " " + shown(it->second) + " is not a laser number in [0, 255]");
    l.laser_id = static_cast<int>(id);
    const auto number = [&](const char* key, bool required, double scale) {
      const auto f = r.kv.find(key);
      if (f == r.kv.end()) {
        if (required) fail(std::string("laser ") + std::to_string(id) + " has no " + key);
        return 0.0;
      }
      double v = 0.0;
      if (!to_double(f->second, v)) fail(std::string(key) + " " + shown(f->second) + " is not a finite number");
      return v * scale;
    };
    const double angle_scale = angles_rad ? kRadToDeg : 1.0;
    l.elevation_deg = number(vert_key, true, angle_scale);
    l.azimuth_offset_deg = number(rot_key, false, angle_scale);
    l.distance_offset = number(dist_key, false, length_scale);
    l.vertical_offset = number(voff_key, false, length_scale);
    l.horizontal_offset = number(hoff_key, false, length_scale);
    lasers.push_back(l);
  }
  std::sort(lasers.begin(), lasers.end(), [](const auto& a, const auto& b) { return a.laser_id < b.laser_id; });
  for (std::size_t i = 0; i < lasers.size(); ++i)
    if (lasers[i].laser_id != static_cast<int>(i))
      throw FormatError(name + ": laser ids must be 0.." + std::to_string(lasers.size() - 1) +
                        " each once; laser " + std::to_string(lasers[i].laser_id) +
                        (i > 0 && lasers[i].laser_id == lasers[i - 1].laser_id ? " appears twice" : " is out of sequence"));
  c.lasers = std::move(lasers);
  return c;
}

void validate_or_format_error(const VelodyneCalibration& c, const std::string& name) {
  try {
    c.validate();
  } catch (const InvalidArgument& e) {
    throw FormatError(name + ": " + e.what());
  }
}

// ------------------------------------------------------------------ YAML subset

std::string_view strip_comment(std::string_view line) {
  char quote = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quote) {
      if (ch == quote) quote = 0;
    } else if (ch == '"' || ch == '\'') {
      quote = ch;
    } else if (ch == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

// "key: value" -> (key, value); false without a ':' followed by a blank or the end.
bool split_key(std::string_view s, std::string_view& key, std::string_view& value) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == ':' && (i + 1 == s.size() || s[i + 1] == ' ' || s[i + 1] == '\t')) {
      key = unquote(trim(s.substr(0, i)));
      value = trim(s.substr(i + 1));
      return !key.empty();
    }
  }
  return false;
}

// "{a: 1, b: 2}" -> entries; no nesting.
void parse_flow_map(std::string_view s, RawLaser& out, const std::string& name, std::size_t line) {
  const auto fail = [&](const std::string& what) -> void {
    throw FormatError(name + ": line " + std::to_string(line) + ": " + what);
  };
  s = trim(s);
  if (s.size() < 2 || s.front() != '{' || s.back() != '}') fail("expected a {key: value, ...} entry");
  s = s.substr(1, s.size() - 2);
  while (!trim(s).empty()) {
    const std::size_t comma = s.find(',');
    const std::string_view part = trim(s.substr(0, comma));
    s = comma == std::string_view::npos ? std::string_view() : s.substr(comma + 1);
    if (part.empty()) continue;
    if (part.find_first_of("{}[]") != std::string_view::npos) fail("nested values are not supported: " + shown(part));
    std::string_view k, v;
    if (!split_key(part, k, v)) fail("expected key: value, got " + shown(part));
    out.kv[std::string(k)] = std::string(v);
  }
}

struct Line {
  std::size_t number = 0;
  std::size_t indent = 0;
  std::string_view text;  // without indentation and comment, trimmed
};

}  // namespace

VelodyneCalibration parse_calibration_yaml(std::string_view text, const std::string& name) {
  if (text.size() > kMaxCalibrationBytes) throw FormatError(name + ": calibration larger than 16 MiB");
  std::vector<Line> lines;
  std::size_t number = 0;
  for (std::size_t pos = 0; pos <= text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    ++number;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    raw = strip_comment(raw);
    std::size_t indent = 0;
    while (indent < raw.size() && raw[indent] == ' ') ++indent;
    const std::string_view body = trim(raw.substr(indent));
    if (body.empty() || body == "---" || body == "...") continue;
    if (indent < raw.size() && raw[indent] == '\t')
      throw FormatError(name + ": line " + std::to_string(number) + ": tab in the indentation (YAML forbids it)");
    if (body.starts_with("%")) continue;  // directive
    lines.push_back({number, indent, body});
  }

  std::map<std::string, std::pair<std::string, std::size_t>, std::less<>> top;
  std::vector<RawLaser> raw;
  bool have_lasers = false;
  for (std::size_t i = 0; i < lines.size();) {
    const Line& ln = lines[i];
    const auto fail = [&](const std::string& what) -> void {
      throw FormatError(name + ": line " + std::to_string(ln.number) + ": " + what);
    };
    std::string_view key, value;
    if (ln.indent != 0 || !split_key(ln.text, key, value)) {
      // "key:" at the end of a line has no blank after the colon.
      if (ln.indent == 0 && ln.text.ends_with(':')) {
        key = trim(ln.text.substr(0, ln.text.size() - 1));
        value = {};
      } else {
        fail("expected a top-level 'key: value', got " + shown(ln.text));
      }
    }
    ++i;
    if (key != "lasers") {
      top[std::string(key)] = {std::string(value), ln.number};
      continue;
    }
    have_lasers = true;
    if (value == "[]") continue;
    if (!value.empty()) fail("expected the list of lasers on the following lines");
    // Block sequence: "- {...}" or "- key: value" followed by more-indented "key: value".
    while (i < lines.size() && (lines[i].indent > 0 || lines[i].text.starts_with("-"))) {
      const Line& item = lines[i];
      if (!item.text.starts_with("-"))
        throw FormatError(name + ": line " + std::to_string(item.number) + ": expected '- ' starting a laser entry");
      if (raw.size() >= kMaxLaserEntries)
        throw FormatError(name + ": more than " + std::to_string(kMaxLaserEntries) + " laser entries");
      RawLaser entry;
      entry.where = item.number;
      std::string_view rest = trim(item.text.substr(1));
      const std::size_t dash_indent = item.indent;
      ++i;
      if (rest.starts_with("{")) {
        std::string joined(rest);
        int depth = 0;
        const auto balance = [&](std::string_view s) {
          for (char ch : s) depth += ch == '{' ? 1 : ch == '}' ? -1 : 0;
        };
        balance(rest);
        while (depth > 0 && i < lines.size()) {
          joined += ' ';
          joined += lines[i].text;
          balance(lines[i].text);
          ++i;
        }
        if (depth != 0) throw FormatError(name + ": line " + std::to_string(item.number) + ": unbalanced braces");
        parse_flow_map(joined, entry, name, item.number);
      } else {
        std::string_view k, v;
        if (!rest.empty()) {
          if (!split_key(rest, k, v))
            throw FormatError(name + ": line " + std::to_string(item.number) + ": expected key: value, got " + shown(rest));
          entry.kv[std::string(k)] = std::string(v);
        }
        while (i < lines.size() && lines[i].indent > dash_indent && !lines[i].text.starts_with("-")) {
          if (!split_key(lines[i].text, k, v))
            throw FormatError(name + ": line " + std::to_string(lines[i].number) + ": expected key: value, got " +
                              shown(lines[i].text));
          entry.kv[std::string(k)] = std::string(v);
          ++i;
        }
      }
      raw.push_back(std::move(entry));
    }
  }
  if (!have_lasers) throw FormatError(name + ": no 'lasers:' list (not a velodyne calibration YAML file)");
  VelodyneCalibration c = build(raw, name, "line", true, 1.0, "laser_id", "vert_correction", "rot_correction",
                                "dist_correction", "vert_offset_correction", "horiz_offset_correction");
  if (const auto it = top.find("distance_resolution"); it != top.end()) {
    double v = 0.0;
    if (!to_double(it->second.first, v))
      throw FormatError(name + ": line " + std::to_string(it->second.second) + ": distance_resolution " +
                        shown(it->second.first) + " is not a number");
    c.distance_resolution = v;
  }
  if (const auto it = top.find("num_lasers"); it != top.end()) {
    long long n = 0;
    if (!to_int(it->second.first, n) || n != static_cast<long long>(c.lasers.size()))
      throw FormatError(name + ": line " + std::to_string(it->second.second) + ": num_lasers " +
                        shown(it->second.first) + " but " + std::to_string(c.lasers.size()) + " laser entries");
  }
  validate_or_format_error(c, name);
  return c;
}

// ------------------------------------------------------------------ XML subset

namespace {

struct XmlNode {
  std::string name;
  std::string text;
  std::vector<XmlNode> children;
  [[nodiscard]] const XmlNode* child(std::string_view n) const {
    for (const auto& c : children)
      if (c.name == n) return &c;
    return nullptr;
  }
};

class XmlParser {
 public:
  XmlParser(std::string_view text, const std::string& name) : s_(text), name_(name) {}

  XmlNode parse_document() {
    skip_misc();
    if (pos_ >= s_.size() || s_[pos_] != '<') fail("no root element (not an XML file)");
    XmlNode root = parse_element(0);
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    std::size_t line = 1;
    for (std::size_t i = 0; i < pos_ && i < s_.size(); ++i) line += s_[i] == '\n';
    throw FormatError(name_ + ": line " + std::to_string(line) + ": " + what);
  }
  void skip_ws() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r' || s_[pos_] == '\n')) ++pos_;
  }
  bool starts(std::string_view t) const { return s_.substr(pos_).starts_with(t); }
  void skip_past(std::string_view t) {
    const std::size_t e = s_.find(t, pos_);
    if (e == std::string_view::npos) fail("unterminated markup (no '" + std::string(t) + "')");
    pos_ = e + t.size();
  }
  // Prolog, comments, doctype, processing instructions.
  void skip_misc() {
    while (true) {
      skip_ws();
      if (starts("<?")) skip_past("?>");
      else if (starts("<!--")) skip_past("-->");
      else if (starts("<!")) skip_past(">");
      else return;
    }
  }
  std::string read_name() {
    const std::size_t b = pos_;
    while (pos_ < s_.size()) {
      const char ch = s_[pos_];
      if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n' || ch == '>' || ch == '/' || ch == '<' || ch == '=') break;
      ++pos_;
    }
    if (pos_ == b) fail("element without a name");
    return std::string(s_.substr(b, pos_ - b));
  }
  XmlNode parse_element(int depth) {
    if (depth > 64) fail("elements nested deeper than 64");
    if (++nodes_ > 200000) fail("more than 200000 elements");
    ++pos_;  // '<'
    XmlNode node;
    node.name = read_name();
    // Attributes are skipped (quoted values may hold '>').
    while (true) {
      if (pos_ >= s_.size()) fail("unterminated tag <" + node.name + ">");
      const char ch = s_[pos_];
      if (ch == '"' || ch == '\'') {
        const std::size_t e = s_.find(ch, pos_ + 1);
        if (e == std::string_view::npos) fail("unterminated attribute value in <" + node.name + ">");
        pos_ = e + 1;
      } else if (ch == '/' && pos_ + 1 < s_.size() && s_[pos_ + 1] == '>') {
        pos_ += 2;
        return node;
      } else if (ch == '>') {
        ++pos_;
        break;
      } else {
        ++pos_;
      }
    }
    while (true) {
      if (pos_ >= s_.size()) fail("element <" + node.name + "> is not closed");
      if (starts("</")) {
        pos_ += 2;
        const std::string end = read_name();
        if (end != node.name) fail("</" + end + "> closes <" + node.name + ">");
        skip_ws();
        if (pos_ >= s_.size() || s_[pos_] != '>') fail("bad closing tag </" + end);
        ++pos_;
        return node;
      }
      if (starts("<!--")) { skip_past("-->"); continue; }
      if (starts("<![CDATA[")) {
        const std::size_t b = pos_ + 9;
        skip_past("]]>");
        node.text.append(s_.substr(b, pos_ - 3 - b));
        continue;
      }
      if (starts("<?")) { skip_past("?>"); continue; }
      if (s_[pos_] == '<') {
        node.children.push_back(parse_element(depth + 1));
        continue;
      }
      const std::size_t e = std::min(s_.find('<', pos_), s_.size());
      if (node.text.size() < 4096) node.text.append(s_.substr(pos_, std::min<std::size_t>(e - pos_, 4096)));
      pos_ = e;
    }
  }

  std::string_view s_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::size_t nodes_ = 0;
};

}  // namespace

VelodyneCalibration parse_calibration_xml(std::string_view text, const std::string& name) {
  if (text.size() > kMaxCalibrationBytes) throw FormatError(name + ": calibration larger than 16 MiB");
  const XmlNode root = XmlParser(text, name).parse_document();
  const XmlNode* db = root.name == "DB" ? &root : root.child("DB");
  if (!db) throw FormatError(name + ": no <DB> element (not a Velodyne calibration db)");
  const XmlNode* points = db->child("points_");
  if (!points) throw FormatError(name + ": no <points_> element in <DB>");
  std::vector<int> enabled;
  if (const XmlNode* en = db->child("enabled_")) {
    for (const auto& item : en->children) {
      if (item.name != "item") continue;
      long long v = 0;
      if (!to_int(item.text, v)) throw FormatError(name + ": <enabled_> item " + shown(trim(item.text)) + " is not 0 or 1");
      enabled.push_back(v != 0);
      if (enabled.size() > kMaxLaserEntries) throw FormatError(name + ": more than 256 <enabled_> items");
    }
  }
  std::vector<RawLaser> raw;
  std::size_t item_no = 0;
  for (const auto& item : points->children) {
    if (item.name != "item") continue;
    ++item_no;
    const XmlNode* px = item.child("px");
    if (!px) throw FormatError(name + ": <points_> item " + std::to_string(item_no) + " has no <px>");
    RawLaser r;
    r.where = item_no;
    for (const auto& f : px->children) r.kv[f.name] = std::string(trim(f.text));
    long long id = 0;
    const auto it = r.kv.find("id_");
    if (it != r.kv.end() && to_int(it->second, id) && id >= 0 && static_cast<std::size_t>(id) < enabled.size() &&
        !enabled[static_cast<std::size_t>(id)])
      continue;  // disabled laser
    raw.push_back(std::move(r));
    if (raw.size() > kMaxLaserEntries) throw FormatError(name + ": more than 256 lasers");
  }
  VelodyneCalibration c = build(raw, name, "<points_> item", false, 0.01, "id_", "vertCorrection_", "rotCorrection_",
                                "distCorrection_", "vertOffsetCorrection_", "horizOffsetCorrection_");
  if (const XmlNode* lsb = db->child("distLSB_")) {
    double v = 0.0;
    if (!to_double(lsb->text, v)) throw FormatError(name + ": <distLSB_> " + shown(trim(lsb->text)) + " is not a number");
    c.distance_resolution = v * 0.01;  // cm
  }
  validate_or_format_error(c, name);
  return c;
}

VelodyneCalibration parse_calibration(std::string_view text, const std::string& name) {
  const std::string_view t = trim(text.substr(0, 4096));
  if (t.starts_with("<")) return parse_calibration_xml(text, name);
  return parse_calibration_yaml(text, name);
}

VelodyneCalibration read_calibration(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open the calibration file");
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxCalibrationBytes) throw FormatError(path.string() + ": calibration larger than 16 MiB");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_calibration(ss.str(), path.string());
}

// ------------------------------------------------------------------ defaults and checks

VelodyneCalibration default_calibration(VelodyneModel model) {
  VelodyneCalibration c;
  if (model == VelodyneModel::Hdl32e) {
    // Even laser ids from -30.67 degrees up, odd ones from -9.33 up, 4/3
    // degree apart: the values of data/calib/32db.yaml (ROS velodyne driver,
    // from Velodyne's db.xml), in radians.
    static constexpr double kEvenRad[16] = {
        -0.5352924815866609, -0.5119050696099369, -0.4886921905584123, -0.4654793115068877,
        -0.44209189953016365, -0.4188790204786391, -0.39566614142711454, -0.3722787294503905,
        -0.3490658503988659, -0.32585297134734137, -0.30246555937061725, -0.2792526803190927,
        -0.25603980126756815, -0.23265238929084414, -0.20943951023931956, -0.18622663118779495};
    static constexpr double kOddRad[16] = {
        -0.1628392174657417, -0.13962634015954636, -0.11641346285335104, -0.09302604738596851,
        -0.06981317007977318, -0.046600292773577856, -0.023212879051524585, 0.0,
        0.023212879051524585, 0.046600292773577856, 0.06981317007977318, 0.09302604738596851,
        0.11641346285335104, 0.13962634015954636, 0.1628392174657417, 0.18622663118779495};
    for (int i = 0; i < 32; ++i) {
      LaserCorrection l;
      l.laser_id = i;
      l.elevation_deg = (i % 2 == 0 ? kEvenRad[i / 2] : kOddRad[i / 2]) * kRadToDeg;
      c.lasers.push_back(l);
    }
  } else if (model == VelodyneModel::Vlp16) {
    for (int i = 0; i < 16; ++i) {
      LaserCorrection l;
      l.laser_id = i;
      l.elevation_deg = i % 2 == 0 ? -15.0 + i : 1.0 + (i - 1);  // -15, 1, -13, 3, ..., -1, 15
      c.lasers.push_back(l);
    }
  } else {
    throw InvalidArgument("default_calibration: the model must be hdl32e or vlp16, not auto");
  }
  return c;
}

void VelodyneCalibration::validate() const {
  if (lasers.size() != 16 && lasers.size() != 32)
    throw InvalidArgument("calibration has " + std::to_string(lasers.size()) +
                          " lasers; svkit decodes the HDL-32E (32) and the VLP-16 (16)");
  if (!(distance_resolution > 0.0 && distance_resolution <= 1.0))
    throw InvalidArgument("calibration distance_resolution must be in (0, 1] m, got " +
                          std::to_string(distance_resolution));
  for (std::size_t i = 0; i < lasers.size(); ++i) {
    const LaserCorrection& l = lasers[i];
    const std::string which = "calibration laser " + std::to_string(i);
    if (l.laser_id != static_cast<int>(i)) throw InvalidArgument(which + " has laser_id " + std::to_string(l.laser_id));
    if (!(std::abs(l.elevation_deg) <= 90.0)) throw InvalidArgument(which + ": elevation must be in [-90, 90] degrees");
    if (!(std::abs(l.azimuth_offset_deg) <= 360.0))
      throw InvalidArgument(which + ": azimuth offset must be in [-360, 360] degrees");
    for (double v : {l.distance_offset, l.vertical_offset, l.horizontal_offset})
      if (!(std::abs(v) <= 100.0)) throw InvalidArgument(which + ": offsets must be within 100 m");
  }
}

std::string VelodyneCalibration::to_json() const {
  return detail::json_text({
      {"lasers", lasers_json(lasers)}, {"distance_resolution", distance_resolution}});
}

std::vector<std::uint16_t> VelodyneCalibration::rings() const {
  std::vector<std::uint16_t> order(lasers.size());
  std::iota(order.begin(), order.end(), std::uint16_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint16_t a, std::uint16_t b) { return lasers[a].elevation_deg < lasers[b].elevation_deg; });
  std::vector<std::uint16_t> ring(lasers.size());
  for (std::size_t r = 0; r < order.size(); ++r) ring[order[r]] = static_cast<std::uint16_t>(r);
  return ring;
}

}  // namespace svkit
