// Operator logs of embertd, embert-sim and embert: one line per event on
// stderr, as logfmt or as JSON lines (the `log_format` key, `--log-format`).
//
// Call sites log a message of key=value fields, as they always have:
//   spdlog::info("event=listening address={}", a);
//   spdlog::warn("event=session_refused tenant={} reason=\"{}\"", QuotedValue(t), msg);
// The formatter installed by SetUpLogging reads those fields back
// (ParseLogFields) and writes every line in one strict format:
//   logfmt: ts=2026-12-14T03:21:04.401234Z level=info event=listening address=unix:/x
//   json:   {"ts":"2026-12-14T03:21:04.401234Z","level":"info","event":"listening",...}
// so that a value holding spaces, quotes, '=' or a newline never breaks a line.
#ifndef EMBERT_RPC_LOG_FORMAT_H_
#define EMBERT_RPC_LOG_FORMAT_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace embert::rpc {

enum class LogFormat { kLogfmt, kJson };

// The names a config or a flag may give, for help texts.
inline constexpr char kLogFormatNames[] = "logfmt|json";

// "logfmt" or "json"; otherwise INVALID_ARGUMENT naming `field` and the value.
absl::StatusOr<LogFormat> ParseLogFormat(absl::string_view field, absl::string_view name);

using LogFields = std::vector<std::pair<std::string, std::string>>;

// The fields of a message, in order. A field starts at a key
// ([A-Za-z_][A-Za-z0-9_.]*) followed by '=' at the start or after a space. A
// value in double quotes ends at the first quote followed by the end or by
// " key="; its C escapes (\" \\ \n \r \t \xHH) are decoded. A bare value runs
// to the next " key=", so an unquoted value with spaces stays whole. Text
// before the first key becomes the field "msg".
LogFields ParseLogFields(absl::string_view message);

// `value` as a logfmt value: as it is when it is non-empty printable ASCII
// without spaces, '"', '=' or '\\'; else in double quotes with '"', '\\',
// \n, \r, \t escaped and every other byte outside 0x20..0x7e as \xHH.
std::string LogfmtValue(absl::string_view value);

// `value` as a JSON string: UTF-8 kept, control characters as \uXXXX (\n,
// \r, \t, \" and \\ short), a byte that is not valid UTF-8 as the text \xHH.
std::string JsonString(absl::string_view value);

// One line, without its newline: ts and level first, then `fields`.
std::string FormatLogLine(LogFormat format, absl::string_view ts, absl::string_view level,
                          const LogFields& fields);

// Makes a logger named `name` on stderr with `format`, `level` (spdlog's
// names: trace ... off) and a flush on every info line the default logger,
// and sends what gRPC logs to it (event=grpc_log file=... message=...).
// Safe to call again (the later call wins).
void SetUpLogging(const std::string& name, LogFormat format, const std::string& level);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_LOG_FORMAT_H_
