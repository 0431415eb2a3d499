// What embertd and embert-sim share at the gRPC edge: unguessable ids for the
// sessions and episodes they hold, and the listening addresses they bind.
#ifndef EMBERT_RPC_SERVER_SUPPORT_H_
#define EMBERT_RPC_SERVER_SUPPORT_H_

#include <grpcpp/server_builder.h>

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace embert::rpc {

// 32 lower-case hex digits from 128 bits of the kernel's CSPRNG (getrandom).
std::string NewRandomId();

// Adds every `listen` address ("host:port" or "unix:/path") to `builder`;
// gRPC writes the bound port of each into (*ports)[i] at BuildAndStart.
void AddListeningPorts(grpc::ServerBuilder& builder, const std::vector<std::string>& listen,
                       std::vector<int>* ports);

// The addresses actually served once BuildAndStart returned: TCP addresses
// with their bound port (so ":0" becomes the chosen one), unix: as given.
// UNAVAILABLE naming the address when a port failed to bind.
absl::StatusOr<std::vector<std::string>> BoundAddresses(const std::vector<std::string>& listen,
                                                        const std::vector<int>& ports);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_SERVER_SUPPORT_H_
