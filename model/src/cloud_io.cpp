#include "bimloc/model/cloud_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <vector>

namespace bimloc::model {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

constexpr std::size_t kPointBytes = 32;  // 6 floats + 2 int32, the same layout in PCD and PLY

std::uint32_t float_bits(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}
float bits_float(std::uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

// Explicit little endian, so that files do not depend on the host's byte order.
void put_le32(char* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xffu);
}
std::uint32_t get_le32(const char* in) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(in[i])) << (8 * i);
  return v;
}

void encode(char* out, const LabelledPoint& p) {
  const std::array<std::uint32_t, 8> words = {
      float_bits(p.position.x()), float_bits(p.position.y()), float_bits(p.position.z()),
      float_bits(p.normal.x()),   float_bits(p.normal.y()),   float_bits(p.normal.z()),
      static_cast<std::uint32_t>(p.label), static_cast<std::uint32_t>(p.object)};
  for (std::size_t i = 0; i < words.size(); ++i) put_le32(out + 4 * i, words[i]);
}

std::string errno_text(int e) { return std::generic_category().message(e); }

void write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t w = ::write(fd, data, size);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category());
    }
    data += w;
    size -= static_cast<std::size_t>(w);
  }
}

// Header, then the points as 32-byte records, into PATH.tmp-XXXXXXXX renamed over PATH: a reader
// (or a crash) never sees a half-written file. O_EXCL with a random suffix instead of mkstemp so
// that the file gets the usual umask permissions, not mkstemp's 0600.
void write_cloud_file(const std::string& path, const std::string& header, const LabelledCloud& cloud) {
  std::random_device entropy;
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    char suffix[16];
    std::snprintf(suffix, sizeof suffix, "%08x", static_cast<unsigned>(entropy()));
    tmp = path + ".tmp-" + suffix;
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) fail(path, "cannot create " + tmp + ": " + errno_text(errno));
  }
  if (fd < 0) fail(path, "cannot create a temporary file next to it");
  try {
    write_all(fd, header.data(), header.size());
    constexpr std::size_t kChunk = 8192;  // points per write
    std::vector<char> buffer(kChunk * kPointBytes);
    for (std::size_t i = 0; i < cloud.points.size(); i += kChunk) {
      const std::size_t n = std::min(kChunk, cloud.points.size() - i);
      for (std::size_t k = 0; k < n; ++k) encode(buffer.data() + k * kPointBytes, cloud.points[i + k]);
      write_all(fd, buffer.data(), n * kPointBytes);
    }
    if (::fsync(fd) != 0) throw std::system_error(errno, std::generic_category());
    const int closed = ::close(fd);
    fd = -1;
    if (closed != 0) throw std::system_error(errno, std::generic_category());
    if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::system_error(errno, std::generic_category());
  } catch (const std::system_error& e) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    fail(path, std::string("cannot write: ") + errno_text(e.code().value()));
  } catch (...) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
}

// ---- PCD reading ----

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

template <class T>
bool parse_number(std::string_view s, T& out) {
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  std::size_t offset = 0;  // bytes into a binary record
  std::size_t token = 0;   // first token in an ascii line
};

// Which of our 8 values a field holds: 0-5 the floats, 6 label, 7 object, -1 none.
int target_of(const std::string& name) {
  static const std::array<const char*, 8> names = {"x", "y", "z", "normal_x", "normal_y", "normal_z", "label", "object"};
  for (std::size_t i = 0; i < names.size(); ++i)
    if (name == names[i]) return static_cast<int>(i);
  return -1;
}

void set_value(LabelledPoint& p, int target, float f, std::int32_t i) {
  if (target < 3)
    p.position[target] = f;
  else if (target < 6)
    p.normal[target - 3] = f;
  else if (target == 6)
    p.label = i;
  else
    p.object = i;
}

}  // namespace

void write_pcd(const std::string& path, const LabelledCloud& cloud) {
  const std::string n = std::to_string(cloud.points.size());
  const std::string header =
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\n"
      "FIELDS x y z normal_x normal_y normal_z label object\n"
      "SIZE 4 4 4 4 4 4 4 4\n"
      "TYPE F F F F F F I I\n"
      "COUNT 1 1 1 1 1 1 1 1\n"
      "WIDTH " + n + "\n"
      "HEIGHT 1\n"
      "VIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS " + n + "\n"
      "DATA binary\n";
  write_cloud_file(path, header, cloud);
}

void write_ply(const std::string& path, const LabelledCloud& cloud) {
  const std::string header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "element vertex " + std::to_string(cloud.points.size()) + "\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property float nx\n"
      "property float ny\n"
      "property float nz\n"
      "property int label\n"
      "property int object\n"
      "end_header\n";
  write_cloud_file(path, header, cloud);
}

LabelledCloud read_pcd(const std::string& path) {
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path, "cannot open: " + errno_text(errno));
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) fail(path, "read error");
  }

  std::vector<PcdField> fields;
  std::vector<std::string_view> sizes, types, counts;
  std::optional<std::uint64_t> width, height, points;
  std::string data;
  std::size_t pos = 0;
  int line_no = 0;
  while (data.empty()) {
    if (pos >= bytes.size()) fail(path, "no DATA line in the header");
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string_view line(bytes.data() + pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto tok = split(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string key(tok[0]);
    const std::string where = "header line " + std::to_string(line_no) + ": ";
    auto one_count = [&](std::optional<std::uint64_t>& v) {
      std::uint64_t x;
      if (tok.size() != 2 || !parse_number(tok[1], x)) fail(path, where + key + " needs one non-negative integer");
      v = x;
    };
    if (key == "VERSION") {
      if (tok.size() != 2 || (tok[1] != "0.7" && tok[1] != ".7"))
        fail(path, where + "unsupported VERSION (only 0.7 is read)");
    } else if (key == "FIELDS") {
      for (std::size_t i = 1; i < tok.size(); ++i) fields.push_back({std::string(tok[i])});
    } else if (key == "SIZE") {
      sizes.assign(tok.begin() + 1, tok.end());
    } else if (key == "TYPE") {
      types.assign(tok.begin() + 1, tok.end());
    } else if (key == "COUNT") {
      counts.assign(tok.begin() + 1, tok.end());
    } else if (key == "WIDTH") {
      one_count(width);
    } else if (key == "HEIGHT") {
      one_count(height);
    } else if (key == "POINTS") {
      one_count(points);
    } else if (key == "VIEWPOINT") {
      // Not applied: PCL stores the sensor pose here but leaves the points as they are.
    } else if (key == "DATA") {
      if (tok.size() != 2) fail(path, where + "DATA needs one of ascii, binary");
      data = std::string(tok[1]);
      if (data == "binary_compressed") fail(path, "DATA binary_compressed is not supported");
      if (data != "ascii" && data != "binary") fail(path, where + "unknown DATA '" + data + "'");
    } else {
      fail(path, where + "unknown header key '" + key + "'");
    }
  }

  if (fields.empty()) fail(path, "no FIELDS in the header");
  if (sizes.size() != fields.size() || types.size() != fields.size())
    fail(path, "SIZE and TYPE must have one entry per field (" + std::to_string(fields.size()) + ")");
  if (!counts.empty() && counts.size() != fields.size())
    fail(path, "COUNT must have one entry per field (" + std::to_string(fields.size()) + ")");
  if (!width) fail(path, "no WIDTH in the header");
  const std::uint64_t h = height.value_or(1);
  if (h != 0 && *width > std::numeric_limits<std::uint32_t>::max() / h) fail(path, "WIDTH*HEIGHT too large");
  const std::uint64_t n = *width * h;
  if (points && *points != n)
    fail(path, "POINTS " + std::to_string(*points) + " != WIDTH*HEIGHT " + std::to_string(n));

  std::array<int, 8> field_of;  // our value -> index into fields
  field_of.fill(-1);
  std::size_t record = 0, tokens = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    PcdField& f = fields[i];
    if (!parse_number(sizes[i], f.size) || (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8))
      fail(path, "field " + f.name + ": bad SIZE '" + std::string(sizes[i]) + "'");
    if (types[i].size() != 1 || (types[i][0] != 'F' && types[i][0] != 'I' && types[i][0] != 'U'))
      fail(path, "field " + f.name + ": bad TYPE '" + std::string(types[i]) + "'");
    f.type = types[i][0];
    if (!counts.empty() && (!parse_number(counts[i], f.count) || f.count < 1 || f.count > 1 << 20))
      fail(path, "field " + f.name + ": bad COUNT '" + std::string(counts[i]) + "'");
    f.offset = record;
    f.token = tokens;
    record += static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);
    tokens += static_cast<std::size_t>(f.count);
    const int t = target_of(f.name);
    if (t < 0) continue;  // a field we do not need (padding "_", rgb, ...)
    if (field_of[static_cast<std::size_t>(t)] >= 0) fail(path, "field " + f.name + " given twice");
    const bool ok = f.size == 4 && f.count == 1 && (t < 6 ? f.type == 'F' : f.type != 'F');
    if (!ok)
      fail(path, "field " + f.name + " must be " + (t < 6 ? "SIZE 4 TYPE F" : "SIZE 4 TYPE I or U") + " COUNT 1");
    field_of[static_cast<std::size_t>(t)] = static_cast<int>(i);
  }
  for (std::size_t t = 0; t < field_of.size(); ++t)
    if (field_of[t] < 0) {
      static const char* names[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z", "label", "object"};
      fail(path, std::string("missing field ") + names[t]);
    }

  LabelledCloud cloud;
  const std::size_t available = pos <= bytes.size() ? bytes.size() - pos : 0;
  if (data == "binary") {
    if (record == 0 || n > available / record)
      fail(path, "truncated: " + std::to_string(available) + " bytes of data, " + std::to_string(n) + " points of " +
                     std::to_string(record) + " bytes expected");
    cloud.points.resize(static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < n; ++k) {
      const char* rec = bytes.data() + pos + k * record;
      LabelledPoint& p = cloud.points[k];
      for (int t = 0; t < 8; ++t) {
        const PcdField& f = fields[static_cast<std::size_t>(field_of[static_cast<std::size_t>(t)])];
        const std::uint32_t w = get_le32(rec + f.offset);
        if (t >= 6 && f.type == 'U' && w > static_cast<std::uint32_t>(std::numeric_limits<std::int32_t>::max()))
          fail(path, "point " + std::to_string(k) + ": " + f.name + " " + std::to_string(w) + " does not fit int32");
        set_value(p, t, bits_float(w), static_cast<std::int32_t>(w));
      }
    }
    return cloud;
  }

  // ascii: one point a line, tokens in field order.
  cloud.points.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(n, available / 16 + 1)));
  std::size_t at = pos;
  while (at < bytes.size()) {
    std::size_t eol = bytes.find('\n', at);
    if (eol == std::string::npos) eol = bytes.size();
    std::string_view line(bytes.data() + at, eol - at);
    at = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto tok = split(line);
    if (tok.empty()) continue;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (cloud.points.size() == n) fail(path, where + "more points than WIDTH*HEIGHT " + std::to_string(n));
    if (tok.size() != tokens)
      fail(path, where + std::to_string(tok.size()) + " values, " + std::to_string(tokens) + " expected");
    LabelledPoint p{};
    for (int t = 0; t < 8; ++t) {
      const PcdField& f = fields[static_cast<std::size_t>(field_of[static_cast<std::size_t>(t)])];
      const std::string_view s = tok[f.token];
      float v = 0.0f;
      std::int32_t i = 0;
      const bool ok = t < 6 ? parse_number(s, v) : parse_number(s, i) && (f.type == 'I' || i >= 0);
      if (!ok) fail(path, where + "bad " + f.name + " value '" + std::string(s) + "'");
      set_value(p, t, v, i);
    }
    cloud.points.push_back(p);
  }
  if (cloud.points.size() != n)
    fail(path, "truncated: " + std::to_string(cloud.points.size()) + " points, WIDTH*HEIGHT " + std::to_string(n));
  return cloud;
}

}  // namespace bimloc::model
