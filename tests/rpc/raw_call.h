// Test support for both daemons' gRPC edges: a unary call whose request is raw
// bytes (which need not parse as the method's request message), optionally
// compressed, through grpc::GenericStub; and the peak memory of a process.
#ifndef EMBERT_TESTS_RPC_RAW_CALL_H_
#define EMBERT_TESTS_RPC_RAW_CALL_H_

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

#include "absl/synchronization/notification.h"
#include "absl/time/time.h"

namespace embert::testing {

// `bytes` as a one-slice ByteBuffer.
inline grpc::ByteBuffer BytesToBuffer(const std::string& bytes) {
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

// Calls `method` ("/embert.v1.Agent/Step") with `request` as the message bytes,
// compressed with `compression`; *response (if not null) gets the reply bytes.
inline grpc::Status RawUnaryCall(const std::shared_ptr<grpc::Channel>& channel, const std::string& method,
                                 const grpc::ByteBuffer& request,
                                 grpc_compression_algorithm compression = GRPC_COMPRESS_NONE,
                                 grpc::ByteBuffer* response = nullptr,
                                 absl::Duration timeout = absl::Seconds(30)) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
  if (compression != GRPC_COMPRESS_NONE) ctx.set_compression_algorithm(compression);
  grpc::ByteBuffer reply;
  grpc::Status status;
  absl::Notification done;
  stub.UnaryCall(&ctx, method, grpc::StubOptions(), &request, response != nullptr ? response : &reply,
                 [&](grpc::Status s) {
                   status = std::move(s);
                   done.Notify();
                 });
  done.WaitForNotification();
  return status;
}

// A channel to `address` without the client's own message size limits.
inline std::shared_ptr<grpc::Channel> UnlimitedChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

// Resets the peak resident memory of process `pid` to its present one (Linux
// clear_refs 5); false if the kernel refuses.
inline bool ResetPeakResident(pid_t pid = getpid()) {
  std::ofstream out("/proc/" + std::to_string(pid) + "/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

// The peak resident memory of process `pid` since it started or since
// ResetPeakResident (VmHWM), in bytes; -1 if unknown.
inline int64_t PeakResidentBytes(pid_t pid = getpid()) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoll(line.substr(6)) * 1024;
  }
  return -1;
}

}  // namespace embert::testing

#endif  // EMBERT_TESTS_RPC_RAW_CALL_H_
