#include "bimloc/model/mesh_io.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <stdexcept>
#include <system_error>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"

namespace bimloc::model {
namespace {

constexpr std::uint64_t kMaxFileBytes = std::uint64_t{1} << 30;
constexpr std::int64_t kMaxIndex = std::numeric_limits<std::uint32_t>::max();

// Readers throw this and parse_mesh turns it into "NAME:LINE: message"; unwinding keeps each reader a
// straight sequence of reads instead of a chain of checked returns.
struct ParseError {
  int line;
  std::string message;
};

[[noreturn]] void fail(int line, std::string message) { throw ParseError{line, std::move(message)}; }

// A token from a hostile file, made safe to print: short and printable.
std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Numbers through core's strict parser (locale independent, a leading '+' allowed); non-finite
// values are refused by number() below with the line.
bool parse_double(std::string_view s, double& out) { return core::parse_number(s, out, core::NonFinite::allow); }
bool parse_int(std::string_view s, std::int64_t& out) { return core::parse_number(s, out); }
bool parse_count(std::string_view s, std::uint64_t& out) { return core::parse_number(s, out); }

double number(std::string_view tok, int line, const char* what) {
  double v = 0;
  if (!parse_double(tok, v)) fail(line, std::string("invalid ") + what + " " + quote(tok));
  if (!std::isfinite(v)) fail(line, std::string("non-finite ") + what + " " + quote(tok));
  return v;
}

void split(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

std::string_view strip_comment(std::string_view line) {
  const std::size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

// Lines of a text file with their 1-based numbers; "\r\n" endings are accepted.
class LineReader {
 public:
  explicit LineReader(std::string_view data) : data_(data) {}
  bool next(std::string_view& line) {
    if (pos_ >= data_.size()) return false;
    std::size_t end = data_.find('\n', pos_);
    if (end == std::string_view::npos) end = data_.size();
    line = data_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end < data_.size() ? end + 1 : end;
    ++line_;
    return true;
  }
  int line() const { return line_; }
  std::size_t offset() const { return pos_; }  // first byte after the current line
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

// Whitespace-separated tokens with the line each one is on, for formats that are token streams
// (ASCII PLY bodies, ASCII STL).
class TokenReader {
 public:
  TokenReader(std::string_view data, int first_line) : data_(data), line_(first_line) {}
  bool next(std::string_view& tok) {
    const int before = line_;
    while (pos_ < data_.size() && is_space(data_[pos_])) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) {
      line_ = before;  // an error at the end of the file names the last line, not the one after it
      return false;
    }
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !is_space(data_[pos_])) ++pos_;
    tok = data_.substr(start, pos_ - start);
    return true;
  }
  void skip_rest_of_line() {
    while (pos_ < data_.size() && data_[pos_] != '\n') ++pos_;
  }
  int line() const { return line_; }
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  int line_;
};

// Index checks run after parsing: OBJ and PLY may reference vertices defined later in the file.
// face_lines holds the line of each face for line-based formats and is empty otherwise; `base` is
// how the file counts (OBJ from 1), so the message shows the number as written.
void check_indices(const Mesh& mesh, const std::vector<int>& face_lines, std::uint32_t base) {
  const std::size_t n = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const std::uint32_t i : mesh.faces[f]) {
      if (i >= n) {
        const int line = f < face_lines.size() ? face_lines[f] : 0;
        std::string msg = face_lines.empty() ? "face " + std::to_string(f) + ": " : std::string();
        fail(line, msg + "vertex index " + std::to_string(std::uint64_t{i} + base) + " out of range (" +
                       std::to_string(n) + " vertices)");
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------- OBJ

Mesh parse_obj(std::string_view data, std::vector<int>& face_lines) {
  Mesh mesh;
  LineReader lines(data);
  std::string_view line;
  std::vector<std::string_view> tok;
  while (lines.next(line)) {
    const int ln = lines.line();
    split(strip_comment(line), tok);
    if (tok.empty()) continue;
    if (tok[0] == "v") {
      // "v x y z [w]" or "v x y z r g b": only the position is used.
      if (tok.size() < 4) fail(ln, "vertex with fewer than 3 coordinates");
      mesh.vertices.emplace_back(number(tok[1], ln, "coordinate"), number(tok[2], ln, "coordinate"),
                                 number(tok[3], ln, "coordinate"));
    } else if (tok[0] == "f") {
      if (tok.size() < 4) fail(ln, "face with " + std::to_string(tok.size() - 1) + " vertices (at least 3 needed)");
      std::vector<std::uint32_t> face;
      face.reserve(tok.size() - 1);
      for (std::size_t k = 1; k < tok.size(); ++k) {
        // "i", "i/j", "i//k", "i/j/k": the vertex index is what precedes the first '/'.
        const std::string_view v = tok[k].substr(0, tok[k].find('/'));
        std::int64_t i = 0;
        if (!parse_int(v, i)) fail(ln, "invalid face vertex " + quote(tok[k]));
        if (i == 0) fail(ln, "face vertex index 0 (OBJ indices start at 1)");
        // Negative indices count back from the last vertex defined so far.
        const std::int64_t idx = i > 0 ? i - 1 : static_cast<std::int64_t>(mesh.vertices.size()) + i;
        if (idx < 0)
          fail(ln, "relative index " + std::to_string(i) + " points before the first vertex (" +
                       std::to_string(mesh.vertices.size()) + " defined so far)");
        if (idx >= kMaxIndex) fail(ln, "vertex index " + std::to_string(i) + " out of range");
        face.push_back(static_cast<std::uint32_t>(idx));
      }
      mesh.faces.push_back(std::move(face));
      face_lines.push_back(ln);
    }
    // vn, vt, vp, usemtl, mtllib, o, g, s, l, p and the free-form keywords carry nothing we use.
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------- OFF

// Next line that is not blank or a comment, split into tokens.
bool next_content(LineReader& lines, std::vector<std::string_view>& tok) {
  std::string_view line;
  while (lines.next(line)) {
    split(strip_comment(line), tok);
    if (!tok.empty()) return true;
  }
  return false;
}

Mesh parse_off(std::string_view data, std::vector<int>& face_lines) {
  Mesh mesh;
  LineReader lines(data);
  std::vector<std::string_view> tok;
  if (!next_content(lines, tok)) fail(lines.line(), "empty OFF file");

  std::vector<std::string_view> counts;
  std::int64_t probe = 0;
  if (parse_int(tok[0], probe)) {
    counts = tok;  // header keyword omitted: the first line is the counts line
  } else {
    const std::size_t at = tok[0].find("OFF");
    if (at == std::string_view::npos) fail(lines.line(), "not an OFF file (header " + quote(tok[0]) + ")");
    const std::string_view prefix = tok[0].substr(0, at);
    if (prefix.find_first_of("4n") != std::string_view::npos)
      fail(lines.line(), "OFF variant " + quote(tok[0]) + " with other than 3 dimensions is not supported");
    // ST (texture), C (colour) and N (normal) only add per-vertex values after x y z.
    if (prefix.find_first_not_of("STCN") != std::string_view::npos)
      fail(lines.line(), "not an OFF file (header " + quote(tok[0]) + ")");
    if (tok.size() > 1 && tok[1] == "BINARY") fail(lines.line(), "binary OFF is not supported");
    // Some writers glue the counts to the keyword ("OFF8 6 0") or put them on the same line.
    const std::string_view rest = tok[0].substr(at + 3);
    if (!rest.empty()) counts.push_back(rest);
    counts.insert(counts.end(), tok.begin() + 1, tok.end());
    if (counts.empty()) {
      if (!next_content(lines, tok)) fail(lines.line(), "missing counts line");
      counts = tok;
    }
  }
  const int counts_line = lines.line();
  std::uint64_t nv = 0;
  std::uint64_t nf = 0;
  if (counts.size() < 2 || !parse_count(counts[0], nv) || !parse_count(counts[1], nf))
    fail(counts_line, "expected vertex and face counts");
  // Every vertex line holds at least "0 0 0\n" and every face line "3 0 1 2\n".
  const std::uint64_t left = lines.remaining();
  if (nv > left / 6 + 1 || nf > left / 8 + 1 || nv * 6 + nf * 8 > left + 16)
    fail(counts_line, "counts " + std::to_string(nv) + " vertices, " + std::to_string(nf) +
                          " faces cannot fit in the " + std::to_string(left) + " bytes left");
  mesh.vertices.reserve(nv);
  mesh.faces.reserve(nf);
  face_lines.reserve(nf);

  for (std::uint64_t i = 0; i < nv; ++i) {
    if (!next_content(lines, tok))
      fail(lines.line(), "file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices");
    const int ln = lines.line();
    if (tok.size() < 3) fail(ln, "vertex with fewer than 3 coordinates");
    mesh.vertices.emplace_back(number(tok[0], ln, "coordinate"), number(tok[1], ln, "coordinate"),
                               number(tok[2], ln, "coordinate"));
  }
  for (std::uint64_t i = 0; i < nf; ++i) {
    if (!next_content(lines, tok))
      fail(lines.line(), "file ends after " + std::to_string(i) + " of " + std::to_string(nf) + " faces");
    const int ln = lines.line();
    std::int64_t n = 0;
    if (!parse_int(tok[0], n)) fail(ln, "invalid face vertex count " + quote(tok[0]));
    if (n < 3) fail(ln, "face with " + std::to_string(n) + " vertices (at least 3 needed)");
    if (static_cast<std::uint64_t>(n) > tok.size() - 1)
      fail(ln, "face announces " + std::to_string(n) + " vertices but lists " + std::to_string(tok.size() - 1));
    std::vector<std::uint32_t> face;
    face.reserve(static_cast<std::size_t>(n));
    for (std::size_t k = 1; k <= static_cast<std::size_t>(n); ++k) {
      std::int64_t idx = 0;
      if (!parse_int(tok[k], idx)) fail(ln, "invalid vertex index " + quote(tok[k]));
      if (idx < 0 || idx >= kMaxIndex) fail(ln, "vertex index " + std::to_string(idx) + " out of range");
      face.push_back(static_cast<std::uint32_t>(idx));
    }
    // Values after the indices are a face colour.
    mesh.faces.push_back(std::move(face));
    face_lines.push_back(ln);
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------- PLY

enum class Scalar : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<Scalar> scalar_type(std::string_view s) {
  if (s == "char" || s == "int8") return Scalar::Int8;
  if (s == "uchar" || s == "uint8") return Scalar::UInt8;
  if (s == "short" || s == "int16") return Scalar::Int16;
  if (s == "ushort" || s == "uint16") return Scalar::UInt16;
  if (s == "int" || s == "int32") return Scalar::Int32;
  if (s == "uint" || s == "uint32") return Scalar::UInt32;
  if (s == "float" || s == "float32") return Scalar::Float32;
  if (s == "double" || s == "float64") return Scalar::Float64;
  return std::nullopt;
}

std::size_t scalar_size(Scalar t) {
  switch (t) {
    case Scalar::Int8:
    case Scalar::UInt8: return 1;
    case Scalar::Int16:
    case Scalar::UInt16: return 2;
    case Scalar::Int32:
    case Scalar::UInt32:
    case Scalar::Float32: return 4;
    case Scalar::Float64: return 8;
  }
  return 1;
}

bool is_integer(Scalar t) { return t != Scalar::Float32 && t != Scalar::Float64; }

struct Property {
  std::string name;
  Scalar type = Scalar::Float32;  // item type for lists
  bool list = false;
  Scalar count_type = Scalar::UInt8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
  int line = 0;
};

enum class PlyFormat : std::uint8_t { Ascii, BinaryLE, BinaryBE };

// Values of an ASCII body: one token each.
class AsciiValues {
 public:
  AsciiValues(std::string_view data, int first_line) : tok_(data, first_line) {}
  double real(Scalar) {
    const std::string_view t = take();
    double v = 0;
    if (!parse_double(t, v)) fail(tok_.line(), "invalid number " + quote(t));
    return v;
  }
  std::int64_t integer(Scalar) {
    const std::string_view t = take();
    std::int64_t v = 0;
    if (!parse_int(t, v)) fail(tok_.line(), "invalid integer " + quote(t));
    return v;
  }
  void skip(Scalar, std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) take();
  }
  // An ASCII value takes at least one character and one separator (the last one may lack it).
  std::uint64_t max_values() const { return tok_.remaining() / 2 + 1; }
  int line() const { return tok_.line(); }
  std::string where(const char*, std::uint64_t) const { return {}; }  // the line says it all

 private:
  std::string_view take() {
    std::string_view t;
    if (!tok_.next(t)) fail(tok_.line(), "unexpected end of file in PLY data");
    return t;
  }
  TokenReader tok_;
};

// Values of a binary body; byte order is assembled by hand so the host's order does not matter.
class BinaryValues {
 public:
  BinaryValues(std::string_view data, std::size_t start, bool big_endian)
      : data_(data), pos_(start), big_(big_endian) {}
  double real(Scalar t) {
    switch (t) {
      case Scalar::Float32: {
        const auto bits = static_cast<std::uint32_t>(raw(4));
        float f = 0;
        std::memcpy(&f, &bits, 4);
        return f;
      }
      case Scalar::Float64: {
        const std::uint64_t bits = raw(8);
        double d = 0;
        std::memcpy(&d, &bits, 8);
        return d;
      }
      default: return static_cast<double>(integer(t));
    }
  }
  // Only called with integer types (the header check rejects float counts and indices).
  std::int64_t integer(Scalar t) {
    const std::uint64_t r = raw(scalar_size(t));
    switch (t) {
      case Scalar::Int8: return static_cast<std::int8_t>(r);
      case Scalar::Int16: return static_cast<std::int16_t>(r);
      case Scalar::Int32: return static_cast<std::int32_t>(r);
      default: return static_cast<std::int64_t>(r);
    }
  }
  void skip(Scalar t, std::uint64_t n) {
    const std::uint64_t size = scalar_size(t);
    if (n > remaining() / size) fail(0, "unexpected end of file in PLY data at byte " + std::to_string(pos_));
    pos_ += static_cast<std::size_t>(n * size);
  }
  std::uint64_t max_values() const { return remaining(); }
  int line() const { return 0; }
  std::string where(const char* what, std::uint64_t i) const {
    return std::string(what) + " " + std::to_string(i) + ": ";
  }
  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::uint64_t raw(std::size_t n) {
    if (n > remaining()) fail(0, "unexpected end of file in PLY data at byte " + std::to_string(pos_));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto b = static_cast<std::uint64_t>(static_cast<unsigned char>(data_[pos_ + i]));
      v |= big_ ? b << (8 * (n - 1 - i)) : b << (8 * i);
    }
    pos_ += n;
    return v;
  }
  std::string_view data_;
  std::size_t pos_;
  bool big_;
};

// Minimal size of one element instance: ASCII counts tokens, binary counts bytes (empty lists).
std::uint64_t min_instance_size(const Element& e, PlyFormat format) {
  std::uint64_t s = 0;
  for (const Property& p : e.props) {
    if (format == PlyFormat::Ascii)
      s += 1;
    else
      s += scalar_size(p.list ? p.count_type : p.type);
  }
  return s;
}

// `what` and `i` name the element instance in binary error messages; the text is only built on failure.
template <class Values>
std::uint64_t list_length(Values& in, const Property& p, const char* what, std::uint64_t i) {
  const std::int64_t n = in.integer(p.count_type);
  if (n < 0) fail(in.line(), in.where(what, i) + "negative list length " + std::to_string(n));
  if (static_cast<std::uint64_t>(n) > in.max_values())
    fail(in.line(), in.where(what, i) + "list length " + std::to_string(n) + " exceeds the data left");
  return static_cast<std::uint64_t>(n);
}

template <class Values>
void skip_property(Values& in, const Property& p, const char* what, std::uint64_t i) {
  const std::uint64_t n = p.list ? list_length(in, p, what, i) : 1;
  in.skip(p.type, n);
}

template <class Values>
void read_ply_body(Values& in, PlyFormat format, const std::vector<Element>& elements, Mesh& mesh,
                   std::vector<int>& face_lines) {
  for (const Element& e : elements) {
    if (e.props.empty() || e.count == 0) continue;  // nothing stored; also avoids a huge empty loop
    const std::uint64_t min = min_instance_size(e, format);
    if (min > 0 && e.count > in.max_values() / min)
      fail(e.line, "element '" + e.name + "' count " + std::to_string(e.count) + " cannot fit in the data left");

    if (e.name == "vertex") {
      int xyz[3] = {-1, -1, -1};
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const std::string& n = e.props[k].name;
        if (n == "x") xyz[0] = static_cast<int>(k);
        if (n == "y") xyz[1] = static_cast<int>(k);
        if (n == "z") xyz[2] = static_cast<int>(k);
      }
      mesh.vertices.reserve(mesh.vertices.size() + e.count);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        Eigen::Vector3d p(0, 0, 0);
        for (std::size_t k = 0; k < e.props.size(); ++k) {
          const Property& prop = e.props[k];
          int axis = -1;
          for (int a = 0; a < 3; ++a)
            if (xyz[a] == static_cast<int>(k)) axis = a;
          if (axis >= 0)
            p[axis] = in.real(prop.type);
          else
            skip_property(in, prop, "vertex", i);
        }
        if (!p.allFinite()) fail(in.line(), in.where("vertex", i) + "non-finite vertex coordinate");
        mesh.vertices.push_back(p);
      }
    } else if (e.name == "face") {
      int list = -1;
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) list = static_cast<int>(k);
      }
      mesh.faces.reserve(mesh.faces.size() + e.count);
      for (std::uint64_t i = 0; i < e.count; ++i) {
        for (std::size_t k = 0; k < e.props.size(); ++k) {
          const Property& prop = e.props[k];
          if (static_cast<int>(k) != list) {
            skip_property(in, prop, "face", i);
            continue;
          }
          const std::uint64_t n = list_length(in, prop, "face", i);
          if (n < 3)
            fail(in.line(), in.where("face", i) + "face with " + std::to_string(n) + " vertices (at least 3 needed)");
          std::vector<std::uint32_t> face;
          face.reserve(static_cast<std::size_t>(n));
          for (std::uint64_t j = 0; j < n; ++j) {
            const std::int64_t idx = in.integer(prop.type);
            if (idx < 0 || idx >= kMaxIndex)
              fail(in.line(), in.where("face", i) + "vertex index " + std::to_string(idx) + " out of range");
            face.push_back(static_cast<std::uint32_t>(idx));
          }
          // Record the line where the face ends (its only line in a well-formed file).
          face_lines.push_back(in.line());
          mesh.faces.push_back(std::move(face));
        }
      }
    } else {
      for (std::uint64_t i = 0; i < e.count; ++i)
        for (const Property& p : e.props) skip_property(in, p, e.name.c_str(), i);
    }
  }
}

Mesh parse_ply(std::string_view data, std::vector<int>& face_lines) {
  LineReader lines(data);
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!lines.next(line)) fail(0, "empty PLY file");
  split(line, tok);
  if (tok.size() != 1 || tok[0] != "ply") fail(1, "not a PLY file (missing 'ply' magic line)");

  std::optional<PlyFormat> format;
  std::vector<Element> elements;
  bool seen_vertex = false;
  bool seen_face = false;
  bool ended = false;
  while (!ended && lines.next(line)) {
    const int ln = lines.line();
    split(line, tok);
    if (tok.empty()) continue;
    const std::string_view kw = tok[0];
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "format") {
      if (tok.size() != 3) fail(ln, "malformed format line");
      if (tok[1] == "ascii")
        format = PlyFormat::Ascii;
      else if (tok[1] == "binary_little_endian")
        format = PlyFormat::BinaryLE;
      else if (tok[1] == "binary_big_endian")
        format = PlyFormat::BinaryBE;
      else
        fail(ln, "unknown PLY format " + quote(tok[1]));
      double version = 0;
      if (!parse_double(tok[2], version) || version != 1.0) fail(ln, "unsupported PLY version " + quote(tok[2]));
    } else if (kw == "element") {
      Element e;
      if (tok.size() != 3 || !parse_count(tok[2], e.count)) fail(ln, "malformed element line");
      e.name = std::string(tok[1]);
      e.line = ln;
      if (e.name == "vertex" || e.name == "face") {
        bool& seen = e.name == "vertex" ? seen_vertex : seen_face;
        if (seen) fail(ln, "second '" + e.name + "' element");
        seen = true;
      }
      elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (elements.empty()) fail(ln, "property before any element");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto ct = scalar_type(tok[2]);
        const auto it = scalar_type(tok[3]);
        if (!ct || !it) fail(ln, "unknown property type in list " + quote(!ct ? tok[2] : tok[3]));
        if (!is_integer(*ct)) fail(ln, "list length type must be an integer type");
        p.list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(tok[4]);
      } else if (tok.size() == 3) {
        const auto t = scalar_type(tok[1]);
        if (!t) fail(ln, "unknown property type " + quote(tok[1]));
        p.type = *t;
        p.name = std::string(tok[2]);
      } else {
        fail(ln, "malformed property line");
      }
      elements.back().props.push_back(std::move(p));
    } else if (kw == "end_header") {
      ended = true;
    } else {
      fail(ln, "unexpected header line starting with " + quote(kw));
    }
  }
  if (!ended) fail(lines.line(), "header has no end_header");
  if (!format) fail(lines.line(), "header has no format line");

  // Check the header's promises on the two elements we read before touching the body.
  bool has_vertex = false;
  for (const Element& e : elements) {
    if (e.name == "vertex") {
      has_vertex = true;
      for (const char* axis : {"x", "y", "z"}) {
        bool found = false;
        for (const Property& p : e.props)
          if (p.name == axis) {
            if (p.list) fail(e.line, std::string("vertex property ") + axis + " is a list");
            found = true;
          }
        if (!found) fail(e.line, std::string("vertex element has no property ") + axis);
      }
    } else if (e.name == "face") {
      bool found = false;
      for (const Property& p : e.props)
        if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          if (!is_integer(p.type)) fail(e.line, "face vertex indices must have an integer type");
          found = true;
        }
      if (!found) fail(e.line, "face element has no vertex_indices list");
    }
  }
  if (!has_vertex) fail(lines.line(), "no vertex element");

  Mesh mesh;
  if (*format == PlyFormat::Ascii) {
    AsciiValues in(data.substr(lines.offset()), lines.line() + 1);
    read_ply_body(in, *format, elements, mesh, face_lines);
  } else {
    BinaryValues in(data, lines.offset(), *format == PlyFormat::BinaryBE);
    read_ply_body(in, *format, elements, mesh, face_lines);
    face_lines.clear();  // no lines in binary data; check_indices reports the face number instead
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------- STL

std::uint32_t le32(std::string_view d, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(d[at + i])) << (8 * i);
  return v;
}

float lef32(std::string_view d, std::size_t at) {
  const std::uint32_t bits = le32(d, at);
  float f = 0;
  std::memcpy(&f, &bits, 4);
  return f;
}

Mesh parse_stl_binary(std::string_view data, std::uint64_t count) {
  Mesh mesh;
  if (count * 3 > static_cast<std::uint64_t>(kMaxIndex)) fail(0, "too many triangles for 32-bit indices");
  mesh.vertices.reserve(static_cast<std::size_t>(count * 3));
  mesh.faces.reserve(static_cast<std::size_t>(count));
  for (std::uint64_t t = 0; t < count; ++t) {
    // Record: normal (3 float), 3 vertices (9 float), 2 attribute bytes. The normal is not needed.
    const std::size_t rec = 84 + static_cast<std::size_t>(t) * 50;
    for (int v = 0; v < 3; ++v) {
      const std::size_t at = rec + 12 + static_cast<std::size_t>(v) * 12;
      const Eigen::Vector3d p(lef32(data, at), lef32(data, at + 4), lef32(data, at + 8));
      if (!p.allFinite()) fail(0, "triangle " + std::to_string(t) + ": non-finite vertex coordinate");
      mesh.vertices.push_back(p);
    }
    const auto base = static_cast<std::uint32_t>(3 * t);
    mesh.faces.push_back({base, base + 1, base + 2});
  }
  return mesh;
}

Mesh parse_stl_ascii(std::string_view data) {
  Mesh mesh;
  TokenReader in(data, 1);
  std::string_view t;
  // Keywords are matched case-insensitively: some exporters write them in capitals.
  const auto expect = [&](const char* word) {
    if (!in.next(t)) fail(in.line(), std::string("unexpected end of file, expected '") + word + "'");
    if (!iequals(t, word)) fail(in.line(), std::string("expected '") + word + "', found " + quote(t));
  };
  while (in.next(t)) {
    if (iequals(t, "solid") || iequals(t, "endsolid")) {
      in.skip_rest_of_line();  // the solid's name
      continue;
    }
    if (!iequals(t, "facet")) fail(in.line(), "expected 'facet', found " + quote(t));
    expect("normal");
    for (int k = 0; k < 3; ++k)
      if (!in.next(t)) fail(in.line(), "unexpected end of file in facet normal");
    expect("outer");
    expect("loop");
    const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
    if (mesh.vertices.size() >= static_cast<std::size_t>(kMaxIndex - 3)) fail(in.line(), "too many vertices");
    for (int v = 0; v < 3; ++v) {
      expect("vertex");
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) {
        if (!in.next(t)) fail(in.line(), "unexpected end of file in vertex");
        p[k] = number(t, in.line(), "coordinate");
      }
      mesh.vertices.push_back(p);
    }
    expect("endloop");
    expect("endfacet");
    mesh.faces.push_back({base, base + 1, base + 2});
  }
  return mesh;
}

Mesh parse_stl(std::string_view data) {
  // Binary STL may begin with "solid" too, so the size check decides: 84 + 50 n bytes.
  std::uint64_t count = 0;
  if (data.size() >= 84) {
    count = le32(data, 80);
    if (84 + 50 * count == data.size()) return parse_stl_binary(data, count);
  }
  std::size_t start = 0;
  while (start < data.size() && is_space(data[start])) ++start;
  const bool solid = data.size() - start >= 5 && iequals(data.substr(start, 5), "solid");
  // ASCII STL never holds a NUL byte; a "solid" file with one is a binary file of the wrong size.
  if (solid && data.find('\0') == std::string_view::npos) return parse_stl_ascii(data);
  if (data.size() < 84)
    fail(0, "not an ASCII STL and too short for a binary STL (" + std::to_string(data.size()) +
                " bytes, at least 84 needed)");
  fail(0, "binary STL header announces " + std::to_string(count) + " triangles (" + std::to_string(84 + 50 * count) +
              " bytes) but the file has " + std::to_string(data.size()) + " bytes (truncated?)");
}

std::string_view extension_of(std::string_view path) {
  const std::size_t slash = path.find_last_of("/\\");
  const std::string_view file = slash == std::string_view::npos ? path : path.substr(slash + 1);
  const std::size_t dot = file.rfind('.');
  return dot == std::string_view::npos ? std::string_view() : file.substr(dot);
}

std::string located(std::string_view name, int line, const std::string& message) {
  return std::string(name) + ":" + std::to_string(line) + ": " + message;
}

}  // namespace

std::optional<MeshFormat> mesh_format_from_path(std::string_view path) {
  const std::string_view ext = extension_of(path);
  if (iequals(ext, ".obj")) return MeshFormat::Obj;
  if (iequals(ext, ".off")) return MeshFormat::Off;
  if (iequals(ext, ".ply")) return MeshFormat::Ply;
  if (iequals(ext, ".stl")) return MeshFormat::Stl;
  return std::nullopt;
}

bool is_supported_mesh_extension(std::string_view path) { return mesh_format_from_path(path).has_value(); }

MeshReadResult parse_mesh(std::string_view bytes, MeshFormat format, std::string_view name) {
  MeshReadResult result;
  try {
    std::vector<int> face_lines;
    std::uint32_t base = 0;
    switch (format) {
      case MeshFormat::Obj:
        result.mesh = parse_obj(bytes, face_lines);
        base = 1;
        break;
      case MeshFormat::Off: result.mesh = parse_off(bytes, face_lines); break;
      case MeshFormat::Ply: result.mesh = parse_ply(bytes, face_lines); break;
      case MeshFormat::Stl: result.mesh = parse_stl(bytes); break;
    }
    check_indices(result.mesh, face_lines, base);
  } catch (const ParseError& e) {
    result.mesh = Mesh{};
    result.reason = located(name, e.line, e.message);
  } catch (const std::bad_alloc&) {
    result.mesh = Mesh{};
    result.reason = located(name, 0, "out of memory");
  } catch (const std::length_error&) {
    result.mesh = Mesh{};
    result.reason = located(name, 0, "out of memory");
  }
  return result;
}

MeshReadResult read_mesh(const std::string& path) {
  MeshReadResult result;
  const auto format = mesh_format_from_path(path);
  if (!format) {
    const std::string_view ext = extension_of(path);
    result.reason =
        located(path, 0,
                ext.empty() ? "unsupported library object format (no file extension; supported: OBJ, OFF, PLY, STL)"
                            : "unsupported library object format " + quote(ext) + " (supported: OBJ, OFF, PLY, STL)");
    return result;
  }
  try {
    core::require_regular_file(path);  // a FIFO would block the reader
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    result.reason = located(path, 0, "cannot read file: " + what.substr(std::min(what.size(), path.size() + 2)));
    return result;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    result.reason = located(path, 0, "cannot open file");
    return result;
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) {
    result.reason = located(path, 0, "cannot determine file size");
    return result;
  }
  if (static_cast<std::uint64_t>(size) > kMaxFileBytes) {
    result.reason = located(path, 0, "file too large for a library object (" + std::to_string(size) + " bytes)");
    return result;
  }
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0, std::ios::beg);
  in.read(bytes.data(), size);
  if (in.gcount() != size) {
    result.reason = located(path, 0, "read error");
    return result;
  }
  return parse_mesh(bytes, *format, path);
}

}  // namespace bimloc::model
