// What the service targets share: a unary call of raw request bytes on a
// daemon running in this process (the daemon's real server on a Unix socket),
// with a tenant's token, and the tokens file that names the tenants.
#ifndef EMBERT_TESTS_FUZZ_SERVICE_CALL_H_
#define EMBERT_TESTS_FUZZ_SERVICE_CALL_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "absl/time/time.h"
#include "google/protobuf/message.h"

namespace embert::fuzz {

// The two tenants of the targets' tokens file, and their tokens.
inline constexpr const char* kTenantTokens[] = {"fuzz-token-alice", "fuzz-token-bob"};

// Writes <dir>/tokens naming both tenants (alice, bob); its path.
std::string WriteTokensFile(const std::string& dir);

// In a request, this stands for the id of the session or episode the target
// opened before the input's calls (same length as the real ids, 32 bytes).
inline const std::string kIdPlaceholder(32, '@');

struct CallResult {
  grpc::Status status;
  std::string response;  // the reply's bytes when OK
};

// Calls `method` ("/embert.v1.Agent/Step") with `request` as its message's
// bytes and `token` as the bearer token. A call that outlives `timeout` is a
// hang: FUZZ_CHECK fails naming the method.
CallResult CallRaw(grpc::Channel& channel, const std::string& method, const std::string& request,
                   const std::string& token, absl::Duration timeout = absl::Seconds(60));

// A channel to a Unix socket path, without client-side message limits.
std::shared_ptr<grpc::Channel> UnixChannel(const std::string& path);

// Checks what every answer of a daemon must be: no UNKNOWN or UNIMPLEMENTED
// (a raw method parses its own request), a message of bounded size, and an
// OK reply that parses as *reply's type (into *reply).
void CheckAnswer(const std::string& method, const CallResult& r, google::protobuf::Message* reply);

}  // namespace embert::fuzz

#endif  // EMBERT_TESTS_FUZZ_SERVICE_CALL_H_
