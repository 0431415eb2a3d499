#include "embert/rpc/socket_buffers.h"

#include <grpc/support/sync.h>
#include <grpcpp/version_info.h>
#include <sys/socket.h>

#include <vector>

// gRPC's socket mutator (src/core/lib/iomgr/socket_mutator.h) is not installed
// with gRPC; ChannelArguments::SetSocketMutator takes one. The layout below is
// gRPC 1.51's, checked against libgrpc.so.29: grpc_socket_mutator_mutate_fd calls
// vtable->mutate_fd_2 (offset 24) with {fd, usage} when it is set.
#if GRPC_CPP_VERSION_MAJOR == 1 && GRPC_CPP_VERSION_MINOR == 51
#define EMBERT_RPC_HAVE_SOCKET_MUTATOR 1

enum grpc_fd_usage : int {
  GRPC_FD_CLIENT_CONNECTION_USAGE,
  GRPC_FD_SERVER_LISTENER_USAGE,
  GRPC_FD_SERVER_CONNECTION_USAGE,
};
struct grpc_mutate_socket_info {
  int fd;
  grpc_fd_usage usage;
};
struct grpc_socket_mutator_vtable {
  bool (*mutate_fd)(int fd, grpc_socket_mutator* mutator);
  int (*compare)(grpc_socket_mutator* a, grpc_socket_mutator* b);
  void (*destroy)(grpc_socket_mutator* mutator);
  bool (*mutate_fd_2)(const grpc_mutate_socket_info* info, grpc_socket_mutator* mutator);
};
struct grpc_socket_mutator {
  const grpc_socket_mutator_vtable* vtable;
  gpr_refcount refcount;
};
void grpc_socket_mutator_init(grpc_socket_mutator* mutator, const grpc_socket_mutator_vtable* vtable);
#endif

namespace embert::rpc {

int SendBufferBytes(int fd) {
  int value = 0;
  socklen_t len = sizeof(value);
  return getsockopt(fd, SOL_SOCKET, SO_SNDBUF, &value, &len) == 0 ? value : -1;
}

#ifdef EMBERT_RPC_HAVE_SOCKET_MUTATOR
namespace {

struct UnixSendBuffer {
  grpc_socket_mutator base;  // first: gRPC hands back &base
  int bytes;
};

bool Grow(int fd, int bytes) {
  int domain = 0;
  socklen_t len = sizeof(domain);
  if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0 || domain != AF_UNIX) return true;
  // best effort: a refused size leaves the kernel default, which still works
  (void)setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof(bytes));
  return true;
}

bool MutateFd(int fd, grpc_socket_mutator* m) {
  return Grow(fd, reinterpret_cast<UnixSendBuffer*>(m)->bytes);
}

bool MutateFd2(const grpc_mutate_socket_info* info, grpc_socket_mutator* m) {
  if (info->usage == GRPC_FD_SERVER_LISTENER_USAGE) return true;
  return Grow(info->fd, reinterpret_cast<UnixSendBuffer*>(m)->bytes);
}

int Compare(grpc_socket_mutator* a, grpc_socket_mutator* b) {
  const int x = reinterpret_cast<UnixSendBuffer*>(a)->bytes, y = reinterpret_cast<UnixSendBuffer*>(b)->bytes;
  return x < y ? -1 : (x > y ? 1 : 0);
}

void Destroy(grpc_socket_mutator* m) { delete reinterpret_cast<UnixSendBuffer*>(m); }

const grpc_socket_mutator_vtable kVtable = {MutateFd, Compare, Destroy, MutateFd2};

// a new mutator holding one reference, which SetSocketMutator takes over
grpc_socket_mutator* NewMutator(int bytes) {
  auto* m = new UnixSendBuffer{};
  m->bytes = bytes;
  grpc_socket_mutator_init(&m->base, &kVtable);
  return &m->base;
}

class SendBufferOption : public grpc::ServerBuilderOption {
 public:
  explicit SendBufferOption(int bytes) : bytes_(bytes) {}
  void UpdateArguments(grpc::ChannelArguments* args) override { SetUnixSendBuffer(args, bytes_); }
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* /*plugins*/) override {}

 private:
  int bytes_;
};

}  // namespace

bool SetUnixSendBuffer(grpc::ChannelArguments* args, int bytes) {
  args->SetSocketMutator(NewMutator(bytes));
  return true;
}

std::unique_ptr<grpc::ServerBuilderOption> UnixSendBufferOption(int bytes) {
  return std::make_unique<SendBufferOption>(bytes);
}

#else

namespace {
class NoOption : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments* /*args*/) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* /*plugins*/) override {}
};
}  // namespace

bool SetUnixSendBuffer(grpc::ChannelArguments* /*args*/, int /*bytes*/) { return false; }
std::unique_ptr<grpc::ServerBuilderOption> UnixSendBufferOption(int /*bytes*/) {
  return std::make_unique<NoOption>();
}

#endif

}  // namespace embert::rpc
