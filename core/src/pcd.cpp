#include "bimloc/core/pcd.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"

namespace bimloc::core {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

void lay_out(PcdHeader& h) {
  h.record_bytes = 0;
  h.values_per_point = 0;
  for (PcdField& f : h.fields) {
    f.offset = h.record_bytes;
    f.column = h.values_per_point;
    h.record_bytes += static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);
    h.values_per_point += static_cast<std::size_t>(f.count);
  }
}

std::uint32_t le32(const unsigned char* p) {
  return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) | (std::uint32_t(p[3]) << 24);
}

// LZF (liblzf's format, as PCL writes it): a control byte below 32 copies ctrl+1 literal bytes; else
// a back reference of length (ctrl >> 5) + 2 (7: plus the next byte) at distance ((ctrl & 31) << 8) +
// next byte + 1.
void lzf_decompress(const unsigned char* in, std::size_t in_size, unsigned char* out, std::size_t out_size,
                    const std::string& path) {
  std::size_t i = 0, o = 0;
  while (i < in_size) {
    const unsigned ctrl = in[i++];
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (i + len > in_size || o + len > out_size)
        fail(path, "binary_compressed: corrupt data (literal run past the end)");
      std::memcpy(out + o, in + i, len);
      i += len;
      o += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (i >= in_size) fail(path, "binary_compressed: corrupt data (truncated back reference)");
        len += in[i++];
      }
      len += 2;
      if (i >= in_size) fail(path, "binary_compressed: corrupt data (truncated back reference)");
      const std::size_t distance = ((ctrl & 31u) << 8) + in[i++] + 1;
      if (distance > o || o + len > out_size)
        fail(path, "binary_compressed: corrupt data (back reference out of range)");
      for (std::size_t k = 0; k < len; ++k, ++o) out[o] = out[o - distance];  // may overlap
    }
  }
  if (o != out_size)
    fail(path, "binary_compressed: " + std::to_string(o) + " bytes after decompression, " + std::to_string(out_size) +
                   " expected");
}

void put_ascii_value(std::string_view tok, const PcdField& f, unsigned char* out, const std::string& where,
                     const std::string& path) {
  bool ok = false;
  if (f.type == 'F') {
    if (f.size == 4) {
      float v;
      ok = parse_number(tok, v, NonFinite::allow);
      if (ok) std::memcpy(out, &v, 4);
    } else if (f.size == 8) {
      double v;
      ok = parse_number(tok, v, NonFinite::allow);
      if (ok) std::memcpy(out, &v, 8);
    }
  } else if (f.type == 'I') {
    std::int64_t v;
    ok = parse_number(tok, v);
    if (ok) {
      const int bits = 8 * f.size;
      ok = bits == 64 || (v >= -(std::int64_t{1} << (bits - 1)) && v < (std::int64_t{1} << (bits - 1)));
      for (int b = 0; ok && b < f.size; ++b)
        out[b] = static_cast<unsigned char>((static_cast<std::uint64_t>(v) >> (8 * b)) & 0xff);
    }
  } else {
    std::uint64_t v;
    ok = parse_number(tok, v);
    if (ok) {
      ok = f.size == 8 || v < (std::uint64_t{1} << (8 * f.size));
      for (int b = 0; ok && b < f.size; ++b) out[b] = static_cast<unsigned char>((v >> (8 * b)) & 0xff);
    }
  }
  if (!ok) fail(path, where + "bad " + f.name + " value '" + std::string(tok) + "'");
}

}  // namespace

int PcdHeader::find(std::string_view name) const {
  for (std::size_t i = 0; i < fields.size(); ++i)
    if (fields[i].name == name) return static_cast<int>(i);
  return -1;
}

PcdHeader make_pcd_header(std::vector<PcdField> fields, std::uint64_t width, std::uint64_t height) {
  PcdHeader h;
  h.fields = std::move(fields);
  h.width = width;
  h.height = height;
  h.points = width * height;
  lay_out(h);
  return h;
}

std::string pcd_header_text(const PcdHeader& h) {
  std::ostringstream os;
  os << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  for (const PcdField& f : h.fields) os << ' ' << f.name;
  os << "\nSIZE";
  for (const PcdField& f : h.fields) os << ' ' << f.size;
  os << "\nTYPE";
  for (const PcdField& f : h.fields) os << ' ' << f.type;
  os << "\nCOUNT";
  for (const PcdField& f : h.fields) os << ' ' << f.count;
  os << "\nWIDTH " << h.width << "\nHEIGHT " << h.height << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << h.points
     << "\nDATA " << h.data << "\n";
  return os.str();
}

double PcdCloud::value(std::size_t point, const PcdField& f, int element) const {
  const unsigned char* p =
      record(point) + f.offset + static_cast<std::size_t>(element) * static_cast<std::size_t>(f.size);
  std::uint64_t u = 0;
  for (int b = 0; b < f.size; ++b) u |= std::uint64_t(p[b]) << (8 * b);
  if (f.type == 'F') {
    if (f.size == 4) {
      const auto w = static_cast<std::uint32_t>(u);
      float v;
      std::memcpy(&v, &w, 4);
      return v;
    }
    double v;
    std::memcpy(&v, &u, 8);
    return v;
  }
  if (f.type == 'I' && f.size < 8 && (u >> (8 * f.size - 1)) & 1u) u |= ~std::uint64_t{0} << (8 * f.size);  // sign
  return f.type == 'I' ? static_cast<double>(static_cast<std::int64_t>(u)) : static_cast<double>(u);
}

PcdCloud read_pcd(const std::string& path, const PcdLimits& limits) { return parse_pcd(read_file(path), path, limits); }

PcdCloud parse_pcd(std::string_view bytes, const std::string& path, const PcdLimits& limits) {
  PcdCloud cloud;
  PcdHeader& h = cloud.header;
  h.data.clear();
  std::vector<std::string_view> sizes, types, counts;
  std::optional<std::uint64_t> width, height, points;
  std::size_t pos = 0;
  int line_no = 0;
  while (h.data.empty()) {
    if (pos >= bytes.size()) fail(path, "not a PCD file: no DATA line in the header");
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) line = strip_bom(line);
    const auto tok = split_whitespace(line);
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
      for (std::size_t i = 1; i < tok.size(); ++i) h.fields.push_back({std::string(tok[i])});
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
      if (tok.size() != 2) fail(path, where + "DATA needs one of ascii, binary, binary_compressed");
      h.data = std::string(tok[1]);
      if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
        fail(path, where + "unknown DATA '" + h.data + "'");
    } else {
      fail(path, where + "unknown header key '" + key + "'");
    }
  }

  if (h.fields.empty()) fail(path, "no FIELDS in the header");
  if (sizes.size() != h.fields.size() || types.size() != h.fields.size())
    fail(path, "SIZE and TYPE must have one entry per field (" + std::to_string(h.fields.size()) + ")");
  if (!counts.empty() && counts.size() != h.fields.size())
    fail(path, "COUNT must have one entry per field (" + std::to_string(h.fields.size()) + ")");
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    PcdField& f = h.fields[i];
    if (!parse_number(sizes[i], f.size) || (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8))
      fail(path, "field " + f.name + ": bad SIZE '" + std::string(sizes[i]) + "'");
    if (types[i].size() != 1 || (types[i][0] != 'F' && types[i][0] != 'I' && types[i][0] != 'U'))
      fail(path, "field " + f.name + ": bad TYPE '" + std::string(types[i]) + "'");
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8) fail(path, "field " + f.name + ": TYPE F needs SIZE 4 or 8");
    if (!counts.empty() && (!parse_number(counts[i], f.count) || f.count < 1 || f.count > 1 << 16))
      fail(path, "field " + f.name + ": bad COUNT '" + std::string(counts[i]) + "' (1 to 65536)");
  }
  lay_out(h);
  if (h.record_bytes > limits.max_record_bytes)
    fail(path, "a point of " + std::to_string(h.record_bytes) + " bytes is more than the limit of " +
                   std::to_string(limits.max_record_bytes));
  if (!width) fail(path, "no WIDTH in the header");
  h.width = *width;
  h.height = height.value_or(1);
  if (h.height != 0 && h.width > limits.max_points / h.height)
    fail(path, "WIDTH*HEIGHT is more than the limit of " + std::to_string(limits.max_points) + " points");
  const std::uint64_t n = h.width * h.height;
  if (points && *points != n) fail(path, "POINTS " + std::to_string(*points) + " != WIDTH*HEIGHT " + std::to_string(n));
  h.points = n;

  const std::size_t available = pos <= bytes.size() ? bytes.size() - pos : 0;
  const unsigned char* data = reinterpret_cast<const unsigned char*>(bytes.data()) + std::min(pos, bytes.size());
  const std::uint64_t total_bytes = n * h.record_bytes;
  if (h.data == "binary") {
    if (total_bytes > available)
      fail(path, "truncated: " + std::to_string(available) + " bytes of data, " + std::to_string(n) + " points of " +
                     std::to_string(h.record_bytes) + " bytes expected");
    cloud.records.assign(data, data + total_bytes);
    return cloud;
  }
  if (h.data == "binary_compressed") {
    if (available < 8) fail(path, "DATA binary_compressed: truncated (no compressed and uncompressed sizes)");
    const std::uint32_t compressed = le32(data), uncompressed = le32(data + 4);
    if (uncompressed != total_bytes)
      fail(path, "DATA binary_compressed: " + std::to_string(uncompressed) +
                     " uncompressed bytes, WIDTH*HEIGHT needs " + std::to_string(total_bytes));
    if (compressed > available - 8)
      fail(path, "DATA binary_compressed: truncated (" + std::to_string(available - 8) + " of " +
                     std::to_string(compressed) + " compressed bytes)");
    // LZF codes at most 264 bytes in a 3-byte back reference: a claim beyond that ratio is a lie, and is
    // refused before the memory is committed.
    if (total_bytes > 88 * static_cast<std::uint64_t>(compressed) + 32)
      fail(path, "DATA binary_compressed: " + std::to_string(compressed) + " compressed bytes cannot hold " +
                     std::to_string(total_bytes) + " bytes of points");
    std::vector<unsigned char> columns(total_bytes);
    if (total_bytes > 0) lzf_decompress(data + 8, compressed, columns.data(), columns.size(), path);
    // Fields are stored one after the other, each for every point: interleave into records.
    cloud.records.resize(total_bytes);
    std::size_t at = 0;
    for (const PcdField& f : h.fields) {
      const std::size_t bytes_of_field = static_cast<std::size_t>(f.size) * static_cast<std::size_t>(f.count);
      for (std::uint64_t k = 0; k < n; ++k, at += bytes_of_field)
        std::memcpy(cloud.records.data() + k * h.record_bytes + f.offset, columns.data() + at, bytes_of_field);
    }
    return cloud;
  }

  // ascii: one point a line, values in field order. Memory grows with the points actually read (a
  // value takes two bytes at least), not with what the header claims.
  cloud.records.reserve(static_cast<std::size_t>(
      std::min<std::uint64_t>(total_bytes, (available / (2 * h.values_per_point) + 1) * h.record_bytes)));
  std::uint64_t k = 0;
  std::size_t at = pos;
  while (at < bytes.size()) {
    std::size_t eol = bytes.find('\n', at);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view line = bytes.substr(at, eol - at);
    at = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto tok = split_whitespace(line);
    if (tok.empty()) continue;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (k == n) fail(path, where + "more points than WIDTH*HEIGHT " + std::to_string(n));
    if (tok.size() != h.values_per_point)
      fail(path, where + std::to_string(tok.size()) + " values, " + std::to_string(h.values_per_point) + " expected");
    cloud.records.resize(cloud.records.size() + h.record_bytes);
    unsigned char* rec = cloud.records.data() + k * h.record_bytes;
    for (const PcdField& f : h.fields)
      for (int e = 0; e < f.count; ++e)
        put_ascii_value(tok[f.column + static_cast<std::size_t>(e)], f,
                        rec + f.offset + static_cast<std::size_t>(e * f.size), where, path);
    ++k;
  }
  if (k != n) fail(path, "truncated: " + std::to_string(k) + " points, WIDTH*HEIGHT " + std::to_string(n));
  return cloud;
}

void write_pcd(const std::string& path, const PcdHeader& header, std::string_view records) {
  if (header.data != "binary") throw std::invalid_argument("write_pcd writes DATA binary only");
  if (records.size() != header.points * header.record_bytes)
    throw std::invalid_argument("write_pcd: records do not match the header's points and fields");
  AtomicFile file(path);
  file.write(pcd_header_text(header));
  file.write(records);
  file.commit();
}

}  // namespace bimloc::core
