#include "bimloc/core/text.h"

#include <charconv>
#include <cmath>
#include <limits>

namespace bimloc::core {
namespace {

template <typename T>
bool parse_whole(std::string_view s, T& value) {
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && (s.front() == '-' || s.front() == '+')) return false;  // "+-1" is no number
  }
  if (s.empty()) return false;
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return false;
  value = v;
  return true;
}

template <typename T>
bool parse_real(std::string_view s, T& value, NonFinite non_finite) {
  T v{};
  if (!parse_whole(s, v)) return false;
  if (non_finite == NonFinite::reject && !std::isfinite(v)) return false;
  value = v;
  return true;
}

}  // namespace

bool parse_number(std::string_view text, double& value, NonFinite non_finite) {
  return parse_real(text, value, non_finite);
}
bool parse_number(std::string_view text, float& value, NonFinite non_finite) {
  return parse_real(text, value, non_finite);
}
bool parse_number(std::string_view text, std::int32_t& value) { return parse_whole(text, value); }
bool parse_number(std::string_view text, std::int64_t& value) { return parse_whole(text, value); }
bool parse_number(std::string_view text, std::uint32_t& value) { return parse_whole(text, value); }
bool parse_number(std::string_view text, std::uint64_t& value) { return parse_whole(text, value); }

bool parse_number_list(std::string_view text, std::vector<double>& out) {
  const char* p = text.data();
  const char* end = text.data() + text.size();
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; };
  while (true) {
    while (p < end && space(*p)) ++p;
    if (p >= end) return true;
    if (*p == '+') ++p;  // from_chars rejects a leading '+', XML Schema allows it
    double x = 0;
    const auto [next, ec] = std::from_chars(p, end, x);
    if (ec == std::errc::result_out_of_range) {
      x = std::numeric_limits<double>::infinity();
    } else if (ec != std::errc()) {
      return false;
    }
    // A number must end at white space or the end ("1.5x" is not one).
    if (next < end && !space(*next)) return false;
    out.push_back(x);
    p = next;
  }
}

std::string_view trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::vector<std::string_view> split_whitespace(std::string_view line) {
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

std::vector<std::string_view> split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t at = line.find(sep, start);
    out.push_back(line.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
    if (at == std::string_view::npos) return out;
    start = at + 1;
  }
}

std::string_view strip_bom(std::string_view text) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  return text;
}

std::string json_error_text(std::string_view what) {
  if (what.rfind("[json.exception.", 0) == 0) {
    const std::size_t close = what.find("] ");
    if (close != std::string_view::npos) what.remove_prefix(close + 2);
  }
  return std::string(what);
}

bool next_line(std::istream& in, std::string& line, int& line_number) {
  if (!std::getline(in, line)) return false;
  ++line_number;
  if (line_number == 1 && strip_bom(line).size() != line.size()) line.erase(0, 3);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

}  // namespace bimloc::core
