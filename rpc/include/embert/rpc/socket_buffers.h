// Larger kernel send buffers on Unix-socket connections, for clients and servers.
//
// A Unix stream socket has no buffer autotuning: the sender may have only
// SO_SNDBUF bytes (net.core.wmem_default, 208 KiB here) in flight, so a
// full-size panorama (~0.75 MB) crosses in four write / EAGAIN / wake-up
// rounds between the two processes, where TCP loopback (autotuned to
// net.ipv4.tcp_wmem's 4 MiB) moves it in one. docs/benchmarks.md "Server".
#ifndef EMBERT_RPC_SOCKET_BUFFERS_H_
#define EMBERT_RPC_SOCKET_BUFFERS_H_

#include <grpcpp/server_builder.h>
#include <grpcpp/support/channel_arguments.h>

#include <memory>

namespace embert::rpc {

// What the kernel grants is capped by net.core.wmem_max (4 MiB on Debian 12),
// then doubled for bookkeeping.
inline constexpr int kUnixSendBufferBytes = 4 << 20;

// Sets SO_SNDBUF to `bytes` on every Unix-socket connection the channel opens
// (TCP is left to the kernel's autotuning). Returns false, changing nothing,
// where this gRPC version's socket-mutator interface is not the one checked
// (gRPC 1.51; the interface is not in gRPC's installed headers).
bool SetUnixSendBuffer(grpc::ChannelArguments* args, int bytes = kUnixSendBufferBytes);

// The same for the connections a server accepts.
std::unique_ptr<grpc::ServerBuilderOption> UnixSendBufferOption(int bytes = kUnixSendBufferBytes);

// The send buffer the kernel reports for `fd` (bytes), or -1; for tests.
int SendBufferBytes(int fd);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_SOCKET_BUFFERS_H_
