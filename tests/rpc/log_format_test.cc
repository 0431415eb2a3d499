// The operators' log format: fields read back from call sites' messages,
// logfmt quoting and escaping, JSON strings, whole lines, and the names.
#include "embert/rpc/log_format.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "embert/rpc/quoted_value.h"

namespace embert::rpc {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Pair;

TEST(ParseLogFields, BareAndQuotedValuesInOrder) {
  EXPECT_THAT(
      ParseLogFields("event=listening address=unix:/tmp/e.sock ms=1.5"),
      ElementsAre(Pair("event", "listening"), Pair("address", "unix:/tmp/e.sock"), Pair("ms", "1.5")));
  EXPECT_THAT(ParseLogFields(R"x(event=serving renderer="surfaceless llvmpipe (LLVM 15)" n=2)x"),
              ElementsAre(Pair("event", "serving"), Pair("renderer", "surfaceless llvmpipe (LLVM 15)"),
                          Pair("n", "2")));
}

TEST(ParseLogFields, QuotedValueValuesAreDecoded) {
  const std::string nasty = std::string("a\"b\n=c \\ d\x01", 11);
  const std::string message = "event=step_received session=" + QuotedValue(nasty) + " x=1";
  EXPECT_THAT(ParseLogFields(message),
              ElementsAre(Pair("event", "step_received"), Pair("session", nasty), Pair("x", "1")));
}

TEST(ParseLogFields, RawQuotesInsideAQuotedValueStayInIt) {
  // error="{}" with a message that itself quotes a value
  EXPECT_THAT(ParseLogFields(R"(event=start_failed error="config: x = "abc" is bad" code=3)"),
              ElementsAre(Pair("event", "start_failed"), Pair("error", R"(config: x = "abc" is bad)"),
                          Pair("code", "3")));
  EXPECT_THAT(ParseLogFields(R"(event=e error="x = "abc"")"),
              ElementsAre(Pair("event", "e"), Pair("error", R"(x = "abc")")));
}

TEST(ParseLogFields, BareValueWithSpacesRunsToTheNextKey) {
  EXPECT_THAT(
      ParseLogFields("event=model_loaded dir=/tmp/my model parameters=12"),
      ElementsAre(Pair("event", "model_loaded"), Pair("dir", "/tmp/my model"), Pair("parameters", "12")));
}

TEST(ParseLogFields, FreeTextBecomesMsgAndAnUnclosedQuoteIsKept) {
  EXPECT_THAT(ParseLogFields("something happened: a = b event=x"),
              ElementsAre(Pair("msg", "something happened: a = b"), Pair("event", "x")));
  EXPECT_THAT(ParseLogFields(R"(event=x v="aaa..." (70 bytes))"),
              ElementsAre(Pair("event", "x"), Pair("v", R"("aaa..." (70 bytes))")));
  EXPECT_TRUE(ParseLogFields("").empty());
}

TEST(LogfmtValue, QuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(LogfmtValue("listening"), "listening");
  EXPECT_EQ(LogfmtValue("unix:/tmp/a.sock"), "unix:/tmp/a.sock");
  EXPECT_EQ(LogfmtValue(""), R"("")");
  EXPECT_EQ(LogfmtValue("a b"), R"("a b")");
  EXPECT_EQ(LogfmtValue("k=v"), R"("k=v")");
  EXPECT_EQ(LogfmtValue(R"(say "hi" \ now)"), R"("say \"hi\" \\ now")");
  EXPECT_EQ(LogfmtValue("l1\nl2\r\t"), R"("l1\nl2\r\t")");
  EXPECT_EQ(LogfmtValue(std::string("\x00\x7f\xc3\xa9", 4)), R"("\x00\x7f\xc3\xa9")");
}

TEST(JsonString, EscapesControlsKeepsUtf8AndShowsBadBytes) {
  EXPECT_EQ(JsonString("plain"), R"("plain")");
  EXPECT_EQ(JsonString("q\"b\\n\n\t"), R"("q\"b\\n\n\t")");
  EXPECT_EQ(JsonString(std::string("\x01\x7f", 2)), R"("\u0001\u007f")");
  EXPECT_EQ(JsonString("caf\xc3\xa9 \xe2\x82\xac"), "\"caf\xc3\xa9 \xe2\x82\xac\"");
  // a lone continuation byte, a truncated sequence, an overlong form, a surrogate
  EXPECT_EQ(JsonString("\x80"), R"("\\x80")");
  EXPECT_EQ(JsonString("\xe2\x82"), R"("\\xe2\\x82")");
  EXPECT_EQ(JsonString("\xc0\xaf"), R"("\\xc0\\xaf")");
  EXPECT_EQ(JsonString("\xed\xa0\x80"), R"("\\xed\\xa0\\x80")");
}

TEST(FormatLogLine, LogfmtAndJsonLines) {
  const LogFields fields = {{"event", "session_refused"}, {"reason", "id = \"x\" taken"}};
  EXPECT_EQ(
      FormatLogLine(LogFormat::kLogfmt, "2026-01-02T03:04:05.000006Z", "warning", fields),
      R"(ts=2026-01-02T03:04:05.000006Z level=warning event=session_refused reason="id = \"x\" taken")");
  EXPECT_EQ(FormatLogLine(LogFormat::kJson, "2026-01-02T03:04:05.000006Z", "warning", fields),
            R"({"ts":"2026-01-02T03:04:05.000006Z","level":"warning","event":"session_refused",)"
            R"("reason":"id = \"x\" taken"})");
}

TEST(ParseLogFormat, NamesAndAClearError) {
  EXPECT_EQ(*ParseLogFormat("log_format", "logfmt"), LogFormat::kLogfmt);
  EXPECT_EQ(*ParseLogFormat("log_format", "json"), LogFormat::kJson);
  absl::StatusOr<LogFormat> bad = ParseLogFormat("log_format", "text");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), R"(log_format = "text" is not one of logfmt|json)");
}

}  // namespace
}  // namespace embert::rpc
