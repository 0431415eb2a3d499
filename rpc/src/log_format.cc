#include "embert/rpc/log_format.h"

#include <time.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include <grpc/support/log.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "spdlog/sinks/stdout_sinks.h"
#include "spdlog/spdlog.h"

namespace embert::rpc {
namespace {

constexpr char kHex[] = "0123456789abcdef";

bool IsKeyStart(char c) { return absl::ascii_isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool IsKeyChar(char c) { return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.'; }

// the length of "key" when `s` starts with "key=", else 0
size_t KeyAt(absl::string_view s) {
  if (s.empty() || !IsKeyStart(s[0])) return 0;
  size_t i = 1;
  while (i < s.size() && IsKeyChar(s[i])) ++i;
  return i < s.size() && s[i] == '=' ? i : 0;
}

// where the next field starts after `from` (a space then "key="), or npos
size_t NextField(absl::string_view s, size_t from) {
  for (size_t i = from; i < s.size(); ++i) {
    if (s[i] == ' ' && KeyAt(s.substr(i + 1)) > 0) return i;
  }
  return absl::string_view::npos;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// the C escapes QuotedValue writes, decoded; anything else is kept as it is
std::string Unescape(absl::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    const char n = i + 1 < s.size() && s[i] == '\\' ? s[i + 1] : '\0';
    const bool hex = n == 'x' && i + 3 < s.size() && HexDigit(s[i + 2]) >= 0 && HexDigit(s[i + 3]) >= 0;
    if (n == 'n' || n == 'r' || n == 't' || n == '"' || n == '\\') {
      out += n == 'n' ? '\n' : n == 'r' ? '\r' : n == 't' ? '\t' : n;
      ++i;
    } else if (hex) {
      out += static_cast<char>(HexDigit(s[i + 2]) * 16 + HexDigit(s[i + 3]));
      i += 3;
    } else {
      out += s[i];
    }
  }
  return out;
}

// the closing quote of a value that opens at s[0], or npos
size_t ClosingQuote(absl::string_view s) {
  for (size_t i = 1; i < s.size(); ++i) {
    if (s[i] == '\\') {
      ++i;
    } else if (s[i] == '"' && (i + 1 == s.size() || (s[i + 1] == ' ' && KeyAt(s.substr(i + 2)) > 0) ||
                               absl::StripTrailingAsciiWhitespace(s.substr(i + 1)).empty())) {
      return i;
    }
  }
  return absl::string_view::npos;
}

// the value at the start of `s`, and how much of `s` it took
std::pair<std::string, size_t> ReadValue(absl::string_view s) {
  if (!s.empty() && s[0] == '"') {
    if (size_t close = ClosingQuote(s); close != absl::string_view::npos) {
      return {Unescape(s.substr(1, close - 1)), close + 1};
    }
  }
  size_t end = NextField(s, 0);
  if (end == absl::string_view::npos) end = s.size();
  return {std::string(absl::StripTrailingAsciiWhitespace(s.substr(0, end))), end};
}

// the length of a valid UTF-8 sequence of 2 to 4 bytes at the start of `s`, else 0
size_t Utf8Sequence(absl::string_view s) {
  const auto b = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char c = b(0);
  const size_t n = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
  if (n == 0 || s.size() < n) return 0;
  for (size_t i = 1; i < n; ++i) {
    if ((b(i) & 0xc0) != 0x80) return 0;
  }
  // overlong forms, surrogates and code points past U+10FFFF
  if ((c == 0xe0 && b(1) < 0xa0) || (c == 0xed && b(1) > 0x9f)) return 0;
  if ((c == 0xf0 && b(1) < 0x90) || (c == 0xf4 && b(1) > 0x8f)) return 0;
  return n;
}

std::string Timestamp(std::chrono::system_clock::time_point t) {
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(t.time_since_epoch()).count();
  const time_t secs = static_cast<time_t>(us / 1000000);
  struct tm tm;
  gmtime_r(&secs, &tm);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%06dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(us % 1000000));
  return buf;
}

// spdlog's formatter: every message through ParseLogFields and FormatLogLine
class EventFormatter : public spdlog::formatter {
 public:
  explicit EventFormatter(LogFormat format) : format_(format) {}

  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const spdlog::string_view_t level = spdlog::level::to_string_view(msg.level);
    const std::string line =
        FormatLogLine(format_, Timestamp(msg.time), absl::string_view(level.data(), level.size()),
                      ParseLogFields(absl::string_view(msg.payload.data(), msg.payload.size())));
    dest.append(line.data(), line.data() + line.size());
    dest.push_back('\n');
  }

  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<EventFormatter>(format_);
  }

 private:
  LogFormat format_;
};

// what gRPC itself reports, as one more event instead of gRPC's own format on stderr
void GrpcLog(gpr_log_func_args* args) {
  const spdlog::level::level_enum level = args->severity == GPR_LOG_SEVERITY_ERROR  ? spdlog::level::err
                                          : args->severity == GPR_LOG_SEVERITY_INFO ? spdlog::level::info
                                                                                    : spdlog::level::debug;
  spdlog::log(level, "event=grpc_log file={}:{} message={}", args->file != nullptr ? args->file : "",
              args->line, LogfmtValue(args->message != nullptr ? args->message : ""));
}

}  // namespace

absl::StatusOr<LogFormat> ParseLogFormat(absl::string_view field, absl::string_view name) {
  if (name == "logfmt") return LogFormat::kLogfmt;
  if (name == "json") return LogFormat::kJson;
  return absl::InvalidArgumentError(absl::StrCat(field, " = ",
                                                 QuotedValue(std::string_view(name.data(), name.size())),
                                                 " is not one of ", kLogFormatNames));
}

LogFields ParseLogFields(absl::string_view message) {
  LogFields fields;
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(message);
  if (KeyAt(rest) == 0) {
    size_t end = NextField(rest, 0);
    if (end == absl::string_view::npos) end = rest.size();
    std::string text(absl::StripTrailingAsciiWhitespace(rest.substr(0, end)));
    if (!text.empty()) fields.emplace_back("msg", std::move(text));
    rest = absl::StripLeadingAsciiWhitespace(rest.substr(end));
  }
  while (size_t key = KeyAt(rest)) {
    auto [value, used] = ReadValue(rest.substr(key + 1));
    fields.emplace_back(std::string(rest.substr(0, key)), std::move(value));
    rest = absl::StripLeadingAsciiWhitespace(rest.substr(key + 1 + used));
  }
  return fields;
}

std::string LogfmtValue(absl::string_view value) {
  bool bare = !value.empty();
  for (char ch : value) {
    const unsigned char c = static_cast<unsigned char>(ch);
    bare = bare && c > 0x20 && c < 0x7f && c != '"' && c != '=' && c != '\\';
  }
  if (bare) return std::string(value);
  std::string out = "\"";
  for (char ch : value) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c == '\n' || c == '\r' || c == '\t') {
      out += c == '\n' ? "\\n" : c == '\r' ? "\\r" : "\\t";
    } else if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      out += {'\\', 'x', kHex[c >> 4], kHex[c & 15]};
    }
  }
  return out + "\"";
}

std::string JsonString(absl::string_view value) {
  std::string out = "\"";
  for (size_t i = 0; i < value.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(value[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += value[i];
    } else if (c == '\n' || c == '\r' || c == '\t') {
      out += c == '\n' ? "\\n" : c == '\r' ? "\\r" : "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      out += {'\\', 'u', '0', '0', kHex[c >> 4], kHex[c & 15]};
    } else if (c < 0x80) {
      out += value[i];
    } else if (size_t n = Utf8Sequence(value.substr(i)); n > 0) {
      out.append(value.data() + i, n);
      i += n - 1;
    } else {
      out += {'\\', '\\', 'x', kHex[c >> 4], kHex[c & 15]};
    }
  }
  return out + "\"";
}

std::string FormatLogLine(LogFormat format, absl::string_view ts, absl::string_view level,
                          const LogFields& fields) {
  std::string out;
  if (format == LogFormat::kJson) {
    absl::StrAppend(&out, "{\"ts\":", JsonString(ts), ",\"level\":", JsonString(level));
    for (const auto& [key, value] : fields)
      absl::StrAppend(&out, ",", JsonString(key), ":", JsonString(value));
    return out + "}";
  }
  absl::StrAppend(&out, "ts=", LogfmtValue(ts), " level=", LogfmtValue(level));
  for (const auto& [key, value] : fields) absl::StrAppend(&out, " ", key, "=", LogfmtValue(value));
  return out;
}

void SetUpLogging(const std::string& name, LogFormat format, const std::string& level) {
  spdlog::drop(name);
  std::shared_ptr<spdlog::logger> logger = spdlog::stderr_logger_mt(name);
  logger->set_formatter(std::make_unique<EventFormatter>(format));
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
  gpr_set_log_function(GrpcLog);
}

}  // namespace embert::rpc
