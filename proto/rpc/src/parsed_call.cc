#include "embert/rpc/parsed_call.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"
#include "google/protobuf/stubs/logging.h"
#include "spdlog/spdlog.h"

namespace embert::rpc {
namespace {

// the last protobuf log line of this thread since ParseRequest cleared it
thread_local std::string last_protobuf_log;

void LogThroughSpdlog(google::protobuf::LogLevel level, const char* filename, int line,
                      const std::string& message) {
  last_protobuf_log = message;
  std::string shown = message;
  std::replace(shown.begin(), shown.end(), '"', '\'');
  std::replace(shown.begin(), shown.end(), '\n', ' ');
  const spdlog::level::level_enum spd = level == google::protobuf::LOGLEVEL_INFO      ? spdlog::level::debug
                                        : level == google::protobuf::LOGLEVEL_WARNING ? spdlog::level::warn
                                                                                      : spdlog::level::err;
  spdlog::log(spd, "event=protobuf_log file={}:{} message=\"{}\"", filename, line, shown);
}

}  // namespace

void RouteProtobufLogs() { google::protobuf::SetLogHandler(&LogThroughSpdlog); }

absl::Status ParseRequest(const grpc::ByteBuffer& raw, google::protobuf::Message* message) {
  grpc::ByteBuffer bytes(raw);  // Deserialize consumes its buffer; the copy shares the slices
  const size_t size = bytes.Length();
  last_protobuf_log.clear();
  if (grpc::SerializationTraits<google::protobuf::Message>::Deserialize(&bytes, message).ok()) {
    return absl::OkStatus();
  }
  const std::string why =
      last_protobuf_log.empty() ? std::string("malformed protobuf wire format") : last_protobuf_log;
  last_protobuf_log.clear();
  return absl::InvalidArgumentError(absl::StrCat("the request (", size, " bytes) does not parse as ",
                                                 message->GetDescriptor()->full_name(), ": ", why));
}

}  // namespace embert::rpc
