// Little-endian fixed-width fields for the map format (map_io.h): a writer that appends and a reader
// that checks every read against the bytes left, so a truncated or corrupt map is an error, never a
// read past the end or an allocation from a count nobody checked.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

namespace bimloc::registration::bytes {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE 754 single and double");

// Fields are stored little-endian whatever the machine: bytes reversed on a big-endian one.
inline void to_little_endian(unsigned char* b, std::size_t n) {
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  if (first == 0)
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
}

template <class T>
void put(std::string& out, T v) {
  static_assert(std::is_arithmetic_v<T>);
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  to_little_endian(b, sizeof(T));
  out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

inline void put_string(std::string& out, const std::string& s) {
  put<std::uint32_t>(out, static_cast<std::uint32_t>(s.size()));
  out += s;
}

class Reader {
 public:
  Reader(std::string_view& bytes, const std::string& name) : in_(bytes), name_(name) {}

  template <class T>
  T get() {
    static_assert(std::is_arithmetic_v<T>);
    need(sizeof(T), "a field");
    unsigned char b[sizeof(T)];
    std::memcpy(b, in_.data(), sizeof(T));
    in_.remove_prefix(sizeof(T));
    to_little_endian(b, sizeof(T));  // and back: the same swap
    T v;
    std::memcpy(&v, b, sizeof(T));
    if constexpr (std::is_floating_point_v<T>)
      if (!std::isfinite(v)) fail("a number that is not finite");
    return v;
  }
  // A count of records of record_bytes each: at most what the bytes left can hold.
  std::uint64_t count(std::size_t record_bytes, const char* what) {
    const auto n = get<std::uint64_t>();
    if (record_bytes > 0 && n > in_.size() / record_bytes)
      fail(std::string("a count of ") + what + " (" + std::to_string(n) + ") larger than the bytes left");
    return n;
  }
  std::string get_string() {
    const auto n = get<std::uint32_t>();
    need(n, "a string");
    std::string s(in_.substr(0, n));
    in_.remove_prefix(n);
    return s;
  }
  void expect(std::string_view magic) {
    if (in_.substr(0, magic.size()) != magic) fail("not a bimloc location map (no '" + std::string(magic) + "')");
    in_.remove_prefix(magic.size());
  }
  std::size_t left() const { return in_.size(); }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(name_ + ": corrupt location map: " + what);
  }

 private:
  void need(std::size_t n, const char* what) {
    if (in_.size() < n)
      fail(std::string("truncated (") + what + " needs " + std::to_string(n) + " bytes, " + std::to_string(in_.size()) +
           " left)");
  }
  std::string_view& in_;
  const std::string& name_;
};

}  // namespace bimloc::registration::bytes
