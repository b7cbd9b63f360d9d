#include "bimloc/core/pcd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace bimloc::core {
namespace {

namespace fs = std::filesystem;

std::string le_floats(std::initializer_list<float> v) {
  std::string out;
  for (float f : v) out.append(reinterpret_cast<const char*>(&f), 4);
  return out;
}

std::string error_of(const std::string& bytes) {
  try {
    parse_pcd(bytes, "t.pcd");
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("t.pcd: ", 0), 0u) << what;
    return what;
  }
  ADD_FAILURE() << "accepted";
  return {};
}

const std::string kXY = "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n";

TEST(Pcd, BinaryRoundTrip) {
  const fs::path p = fs::temp_directory_path() / "bimloc_core_rt.pcd";
  const PcdHeader h = make_pcd_header({{"x", 4, 'F', 1}, {"label", 4, 'I', 1}, {"rgb", 1, 'U', 3}}, 2, 1);
  EXPECT_EQ(h.record_bytes, 11u);
  std::string rec(22, '\0');
  const float x0 = 1.25f, x1 = -3.5f;
  const std::int32_t l0 = -7, l1 = 9;
  std::memcpy(&rec[0], &x0, 4), std::memcpy(&rec[4], &l0, 4), rec[8] = 1, rec[9] = 2, rec[10] = static_cast<char>(250);
  std::memcpy(&rec[11], &x1, 4), std::memcpy(&rec[15], &l1, 4);
  write_pcd(p.string(), h, rec);
  const PcdCloud c = read_pcd(p.string());
  ASSERT_EQ(c.size(), 2u);
  const PcdHeader& r = c.header;
  EXPECT_EQ(c.value(0, r.fields[0]), 1.25);
  EXPECT_EQ(c.value(1, r.fields[0]), -3.5);
  EXPECT_EQ(c.value(0, r.fields[1]), -7);
  EXPECT_EQ(c.value(1, r.fields[1]), 9);
  EXPECT_EQ(c.value(0, r.fields[2], 2), 250);
  EXPECT_EQ(r.find("rgb"), 2);
  EXPECT_EQ(r.find("z"), -1);
}

TEST(Pcd, AsciiWithNanAndCrlf) {
  const PcdCloud c = parse_pcd(
      "VERSION 0.7\r\nFIELDS x y\r\nSIZE 4 8\r\nTYPE F F\r\nWIDTH 2\r\nDATA ascii\r\n1.5 nan\r\n-2 +3e2\r\n", "t.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.value(0, c.header.fields[0]), 1.5);
  EXPECT_TRUE(std::isnan(c.value(0, c.header.fields[1])));
  EXPECT_EQ(c.value(1, c.header.fields[1]), 300.0);
}

TEST(Pcd, BinaryCompressedIsDecodedAndInterleaved) {
  // Two points, fields x and y: stored column by column (x0 x1 y0 y1) in one LZF literal run
  // (control byte 15: 16 literal bytes follow).
  const std::string columns = le_floats({1, 2, 3, 4});
  std::string data = std::string("\x11\0\0\0\x10\0\0\0", 8) + '\x0f' + columns;  // 17 compressed, 16 bytes
  const PcdCloud c = parse_pcd(kXY + "DATA binary_compressed\n" + data, "t.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.value(0, c.header.fields[0]), 1);
  EXPECT_EQ(c.value(0, c.header.fields[1]), 3);
  EXPECT_EQ(c.value(1, c.header.fields[0]), 2);
  EXPECT_EQ(c.value(1, c.header.fields[1]), 4);
}

TEST(Pcd, LzfBackReferencesRepeatEarlierBytes) {
  // 1.0f literally (control 3), then a back reference of 12 bytes at distance 4: control 0xE0 (length
  // 7 + the next byte 3, + 2 = 12; distance high bits 0), length byte 3, distance low byte 3 (+1 = 4).
  const std::string one = le_floats({1});
  const std::string lzf = std::string("\x03", 1) + one + std::string("\xE0\x03\x03", 3);
  const std::string data = std::string("\x08\0\0\0\x10\0\0\0", 8) + lzf;
  const PcdCloud c = parse_pcd(kXY + "DATA binary_compressed\n" + data, "t.pcd");
  for (std::size_t i = 0; i < 2; ++i)
    for (const PcdField& f : c.header.fields) EXPECT_EQ(c.value(i, f), 1.0);
  // A reference before the start of the output is corrupt data, not a crash.
  const std::string bad =
      std::string("\x08\0\0\0\x10\0\0\0", 8) + std::string("\x03", 1) + one + std::string("\xE0\x03\x09", 3);
  EXPECT_NE(error_of(kXY + "DATA binary_compressed\n" + bad).find("corrupt"), std::string::npos);
}

TEST(Pcd, HeadersThatLieAreRefusedBeforeMemoryIsCommitted) {
  // 15000 x 15000 points of 12 bytes declared in a file of a few bytes: truncated, not 2.7 GB allocated.
  const std::string huge =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 15000\nHEIGHT 15000\nDATA binary\n";
  EXPECT_NE(error_of(huge + "abc").find("truncated"), std::string::npos);
  const std::string huge_ascii = "VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE F\nWIDTH 15000\nHEIGHT 15000\nDATA ascii\n1\n";
  EXPECT_NE(error_of(huge_ascii).find("truncated"), std::string::npos);
  EXPECT_NE(error_of("VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE F\nWIDTH 100000\nHEIGHT 100000\nDATA binary\n").find("limit"),
            std::string::npos);
  EXPECT_NE(error_of("FIELDS x\nSIZE 4\nTYPE F\nCOUNT 0\nWIDTH 1\nDATA ascii\n1\n").find("bad COUNT"),
            std::string::npos);
  EXPECT_NE(error_of("FIELDS x\nSIZE 4\nTYPE F\nCOUNT -1\nWIDTH 1\nDATA ascii\n1\n").find("bad COUNT"),
            std::string::npos);
  EXPECT_NE(error_of("FIELDS x\nSIZE 3\nTYPE F\nWIDTH 1\nDATA ascii\n1\n").find("bad SIZE"), std::string::npos);
  EXPECT_NE(error_of(kXY + "DATA binary_compressed\n" + std::string("\x05\0\0\0\xff\0\0\0", 8)).find("uncompressed"),
            std::string::npos);
  EXPECT_NE(error_of(kXY + "DATA ascii\n1 2\n3\n").find("1 values, 2 expected"), std::string::npos);
  EXPECT_NE(error_of(kXY + "DATA ascii\n1 2\n3 4\n5 6\n").find("more points"), std::string::npos);
  EXPECT_NE(error_of("hello\n").find("unknown header key"), std::string::npos);
  EXPECT_NE(error_of("").find("no DATA"), std::string::npos);
  // 10^7 points of 12 bytes from 10 compressed bytes: LZF expands at most 88-fold (264 bytes from a
  // 3-byte back reference), so 120 MB cannot be there and none is allocated.
  const std::string sizes("\x0a\0\0\0\x00\x0e\x27\x07", 8);  // 10, then 120,000,000 little-endian
  EXPECT_NE(error_of("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 10000000\nHEIGHT 1\n"
                     "DATA binary_compressed\n" +
                     sizes + std::string(10, '\0'))
                .find("cannot hold"),
            std::string::npos);
}

}  // namespace
}  // namespace bimloc::core
