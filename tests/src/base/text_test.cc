#include "rtwin/src/base/text.h"

#include <gtest/gtest.h>

namespace rtw {
namespace {

TEST(TextTest, TrimAndStem) {
  EXPECT_EQ(Trim(" \t a b \r\n"), "a b");
  EXPECT_EQ(Trim(""), "");
  EXPECT_EQ(Stem("data/trials/Suturing_B001.txt"), "Suturing_B001");
  EXPECT_EQ(Stem("noext"), "noext");
}

TEST(TextTest, ClipBoundsAndEscapes) {
  EXPECT_EQ(Clip("abc"), "abc");
  const std::string big(10 << 20, 'x');
  const std::string c = Clip(big);
  EXPECT_EQ(c, std::string(80, 'x') + "... (10485760 bytes)");
  EXPECT_EQ(Clip("a\xFF" "b\x01"), "a\\xFFb\\x01");
  // A multi-byte character is never cut in half.
  EXPECT_EQ(Clip("\xC3\xA9\xC3\xA9", 3), "\xC3\xA9\xC3\xA9");
  EXPECT_TRUE(IsValidUtf8("caf\xC3\xA9"));
  EXPECT_FALSE(IsValidUtf8("caf\xFF"));
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));  // a UTF-16 surrogate
}

}  // namespace
}  // namespace rtw
