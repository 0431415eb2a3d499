#include "embert/rpc/parsed_call.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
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

// the request's string field that names its session or episode, or null
const google::protobuf::FieldDescriptor* SessionKeyField(const google::protobuf::Descriptor& type) {
  for (const char* name : {"session_id", "episode_id"}) {
    const google::protobuf::FieldDescriptor* f = type.FindFieldByName(name);
    if (f != nullptr && f->type() == google::protobuf::FieldDescriptor::TYPE_STRING && !f->is_repeated())
      return f;
  }
  return nullptr;
}

}  // namespace

absl::Status CheckSessionKey(const grpc::ServerContextBase& context,
                             const google::protobuf::Message& request) {
  const auto& metadata = context.client_metadata();
  const size_t count = metadata.count(kSessionKeyMetadata);
  if (count == 0) return absl::OkStatus();
  const google::protobuf::FieldDescriptor* field = SessionKeyField(*request.GetDescriptor());
  if (field == nullptr) return absl::OkStatus();  // a call about no session: the balancer's business only
  if (count > 1) {
    return absl::InvalidArgumentError(absl::StrCat(kSessionKeyMetadata, " appears ", count,
                                                   " times in the request metadata; at most once"));
  }
  const grpc::string_ref key = metadata.find(kSessionKeyMetadata)->second;
  const std::string_view header(key.data(), key.size());
  std::string scratch;
  const std::string& body = request.GetReflection()->GetStringReference(request, field, &scratch);
  if (header == body) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(kSessionKeyMetadata, " = ", QuotedValue(header), " but ",
                                                 field->name(), " = ", QuotedValue(body),
                                                 "; they must be equal (docs/api.md, \"Session key\")"));
}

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
