#include "embert/rpc/quoted_value.h"

#include <gtest/gtest.h>

#include <string>

namespace embert::rpc {
namespace {

TEST(QuotedValue, ShortPrintableValuesAreQuotedAsTheyAre) {
  EXPECT_EQ(QuotedValue(""), "\"\"");
  EXPECT_EQ(QuotedValue("valid_seen/a b"), "\"valid_seen/a b\"");
  EXPECT_EQ(QuotedValue(std::string(64, 'x')), "\"" + std::string(64, 'x') + "\"");
}

TEST(QuotedValue, NonPrintableBytesAndQuotesAreEscaped) {
  EXPECT_EQ(QuotedValue(std::string("a\0b", 3)), "\"a\\x00b\"");
  EXPECT_EQ(QuotedValue("say \"hi\"\\\n\t\r"), "\"say \\\"hi\\\"\\\\\\n\\t\\r\"");
  EXPECT_EQ(QuotedValue("\x7f\x80\xff\x1b"), "\"\\x7f\\x80\\xff\\x1b\"");
  EXPECT_EQ(QuotedValue("caf\xc3\xa9"), "\"caf\\xc3\\xa9\"");  // UTF-8 too: messages stay ASCII
}

TEST(QuotedValue, LongValuesAreCutAndTheirLengthSaid) {
  EXPECT_EQ(QuotedValue(std::string(65, 'y')), "\"" + std::string(64, 'y') + "...\" (65 bytes)");
  const std::string big(8 << 20, '\0');
  const std::string shown = QuotedValue(big);
  EXPECT_EQ(shown.size(), 1 + 64 * 4 + std::string("...\" (8388608 bytes)").size());
  EXPECT_EQ(shown.substr(shown.size() - 20), "...\" (8388608 bytes)");
}

}  // namespace
}  // namespace embert::rpc
