#include "bimloc/core/text.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace bimloc::core {
namespace {

TEST(Text, NumbersAreTheWholeField) {
  double v = 0;
  EXPECT_TRUE(parse_number("1.5", v));
  EXPECT_EQ(v, 1.5);
  EXPECT_TRUE(parse_number("+2e3", v));
  EXPECT_EQ(v, 2000.0);
  EXPECT_TRUE(parse_number("-0.25", v));
  EXPECT_EQ(v, -0.25);
  for (const char* bad : {"", " 1", "1 ", "1.5x", "abc", "+", "-", "+-1", "++1", "1,5", "0x10"}) {
    double w = 7;
    EXPECT_FALSE(parse_number(bad, w)) << bad;
    EXPECT_EQ(w, 7) << "a failed parse leaves the value: " << bad;
  }
}

TEST(Text, NonFiniteOnlyWhenAllowed) {
  double v = 0;
  for (const char* s : {"nan", "NaN", "inf", "-inf", "infinity", "1e400"}) {
    EXPECT_FALSE(parse_number(s, v)) << s;
  }
  EXPECT_TRUE(parse_number("nan", v, NonFinite::allow));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(parse_number("-inf", v, NonFinite::allow));
  EXPECT_EQ(v, -std::numeric_limits<double>::infinity());
  float f = 0;
  EXPECT_FALSE(parse_number("1e39", f)) << "float overflow";
  EXPECT_TRUE(parse_number("3.5", f));
  EXPECT_EQ(f, 3.5f);
}

TEST(Text, IntegersRefuseFractionsSignsAndOverflow) {
  std::int32_t i = 0;
  EXPECT_TRUE(parse_number("-42", i));
  EXPECT_EQ(i, -42);
  EXPECT_FALSE(parse_number("4.5", i));
  EXPECT_FALSE(parse_number("2147483648", i));  // 2^31
  EXPECT_TRUE(parse_number("2147483647", i));
  std::uint64_t u = 0;
  EXPECT_FALSE(parse_number("-1", u));
  EXPECT_FALSE(parse_number("+-1", u));
  EXPECT_FALSE(parse_number("18446744073709551616", u));  // 2^64
  EXPECT_TRUE(parse_number("18446744073709551615", u));
  EXPECT_EQ(u, 18446744073709551615ull);
  EXPECT_FALSE(parse_number("99999999999", i)) << "the overflow that atoi wraps to 1215752191";
}

TEST(Text, NumberListsOfAPosList) {
  std::vector<double> v;
  EXPECT_TRUE(parse_number_list(" 1 +2.5\n-3e2\t4 ", v));
  EXPECT_EQ(v, (std::vector<double>{1, 2.5, -300, 4}));
  v.clear();
  EXPECT_TRUE(parse_number_list("", v));
  EXPECT_TRUE(v.empty());
  for (const char* bad : {"1 x", "1.5x 2", "1,2", "1.52.3", "1-2"}) {
    std::vector<double> w;
    EXPECT_FALSE(parse_number_list(bad, w)) << bad;
  }
  v.clear();
  EXPECT_TRUE(parse_number_list("nan 1e999", v));  // the reader reports non-finite coordinates itself
  ASSERT_EQ(v.size(), 2u);
  EXPECT_TRUE(std::isnan(v[0]));
  EXPECT_TRUE(std::isinf(v[1]));
}

TEST(Text, TrimSplitBom) {
  EXPECT_EQ(trim(" \t a b \r\n"), "a b");
  EXPECT_EQ(trim(""), "");
  EXPECT_EQ(lower("AbC-Ä"), "abc-Ä");
  const auto w = split_whitespace("  x \t y  z ");
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[2], "z");
  const auto c = split("a,,b,", ',');
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[1], "");
  EXPECT_EQ(c[3], "");
  EXPECT_EQ(strip_bom("\xEF\xBB\xBFimage,t"), "image,t");
  EXPECT_EQ(strip_bom("image"), "image");
}

TEST(Text, LinesLoseTheByteOrderMarkAndWindowsLineEnds) {
  std::istringstream in("\xEF\xBB\xBFimage,t\r\n000000.png,0.5\r\n\xEF\xBB\xBFkept\n");
  std::string line;
  int n = 0;
  ASSERT_TRUE(next_line(in, line, n));
  EXPECT_EQ(line, "image,t");
  EXPECT_EQ(n, 1);
  ASSERT_TRUE(next_line(in, line, n));
  EXPECT_EQ(line, "000000.png,0.5");
  ASSERT_TRUE(next_line(in, line, n));
  EXPECT_EQ(line, "\xEF\xBB\xBFkept") << "a BOM is a file's first bytes only";
  EXPECT_EQ(n, 3);
  EXPECT_FALSE(next_line(in, line, n));
}

TEST(Text, JsonErrorsLoseTheLibraryTag) {
  EXPECT_EQ(json_error_text("[json.exception.type_error.302] type must be number, but is string"),
            "type must be number, but is string");
  EXPECT_EQ(json_error_text("cannot open"), "cannot open");
}

}  // namespace
}  // namespace bimloc::core
