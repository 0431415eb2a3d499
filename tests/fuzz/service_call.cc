#include "service_call.h"

#include <grpcpp/generic/generic_stub.h>

#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "embert/rpc/auth.h"
#include "fuzz_target.h"

namespace embert::fuzz {

// the longest error message a daemon may answer with (fields are quoted cut short)
constexpr size_t kMaxErrorMessage = 2048;

std::string WriteTokensFile(const std::string& dir) {
  const std::string path = dir + "/tokens";
  const std::string text =
      absl::StrCat("# the fuzz targets' tenants\nalice ", rpc::Sha256Hex(kTenantTokens[0]), "\nbob ",
                   rpc::Sha256Hex(kTenantTokens[1]), "\n");
  FUZZ_CHECK(WriteFileBytes(path, text), "cannot write %s", path.c_str());
  return path;
}

CallResult CallRaw(grpc::Channel& channel, const std::string& method, const std::string& request,
                   const std::string& token, absl::Duration timeout) {
  grpc::GenericStub stub(std::shared_ptr<grpc::Channel>(&channel, [](grpc::Channel*) {}));
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  ctx.AddMetadata("authorization", "Bearer " + token);
  grpc::Slice slice(request);
  const grpc::ByteBuffer buffer(&slice, 1);
  grpc::ByteBuffer reply;
  CallResult out;
  absl::Notification done;
  stub.UnaryCall(&ctx, method, grpc::StubOptions(), &buffer, &reply, [&](grpc::Status s) {
    out.status = std::move(s);
    done.Notify();
  });
  done.WaitForNotification();
  FUZZ_CHECK(out.status.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED,
             "%s took longer than %s (a hang)", method.c_str(), absl::FormatDuration(timeout).c_str());
  if (out.status.ok()) {
    std::vector<grpc::Slice> slices;
    FUZZ_CHECK(reply.Dump(&slices).ok(), "%s: the reply cannot be read", method.c_str());
    for (const grpc::Slice& s : slices)
      out.response.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  return out;
}

std::shared_ptr<grpc::Channel> UnixChannel(const std::string& path) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return grpc::CreateCustomChannel("unix:" + path, grpc::InsecureChannelCredentials(), args);
}

void CheckAnswer(const std::string& method, const CallResult& r, google::protobuf::Message* reply) {
  const grpc::StatusCode code = r.status.error_code();
  FUZZ_CHECK(code != grpc::StatusCode::UNKNOWN && code != grpc::StatusCode::UNIMPLEMENTED,
             "%s answered %d: %s", method.c_str(), static_cast<int>(code), r.status.error_message().c_str());
  FUZZ_CHECK(r.status.error_message().size() <= kMaxErrorMessage, "%s answered a %zu-byte message: %.200s...",
             method.c_str(), r.status.error_message().size(), r.status.error_message().c_str());
  if (!r.status.ok()) return;
  FUZZ_CHECK(reply->ParseFromString(r.response), "%s: an OK reply does not parse as %s", method.c_str(),
             reply->GetTypeName().c_str());
}

}  // namespace embert::fuzz
