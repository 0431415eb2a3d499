#include "embert/client/channel.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"
#include "embert/rpc/socket_buffers.h"

namespace embert::client {

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& address,
                                                           const ChannelOptions& options) {
  bool is_unix = address.rfind("unix:", 0) == 0;
  bool is_uri = address.find("://") != std::string::npos;
  if (is_unix ? address.size() <= 5 : (!is_uri && address.rfind(':') == std::string::npos)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "address '", address, "' is neither host:port nor unix:/path"));
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_message_bytes);
  args.SetMaxSendMessageSize(options.max_send_message_bytes);
  // a full-size panorama (~0.75 MB) fits the first flow-control window
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4 << 20);
  // a panorama in one write on Unix sockets, as on TCP loopback (socket_buffers.h)
  rpc::SetUnixSendBuffer(&args);
  if (options.own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

absl::Status WaitConnected(const std::shared_ptr<grpc::Channel>& channel,
                           const std::string& address, absl::Duration timeout) {
  if (channel->WaitForConnected(absl::ToChronoTime(absl::Now() + timeout))) {
    return absl::OkStatus();
  }
  return absl::UnavailableError(absl::StrCat("cannot connect to '", address, "' within ",
                                             absl::FormatDuration(timeout)));
}

std::string DefaultServerAddress() {
  const char* env = std::getenv("EMBERT_SERVER");
  return env != nullptr && *env != '\0' ? env : kDefaultServerAddress;
}

std::string DefaultSimAddress() {
  const char* env = std::getenv("EMBERT_SIM");
  return env != nullptr && *env != '\0' ? env : kDefaultSimAddress;
}

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

}  // namespace embert::client
