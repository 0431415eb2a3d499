// A unary call on a raw (ByteBuffer) gRPC method whose request and response
// the service parses and serializes itself.
//
// gRPC 1.51's typed callback methods answer a request that does not parse as
// the method's message with UNIMPLEMENTED and an empty message
// (CallbackUnaryHandler::RunHandler replaces the handler by an
// UnimplementedUnaryReactor), and protobuf writes its reason to stderr in its
// own format. On a raw method the service parses the bytes itself and answers
// INVALID_ARGUMENT naming the message type and protobuf's reason; protobuf's
// log lines go through spdlog (RouteProtobufLogs).
//
//   ParsedCall<v1::StepRequest, v1::StepResponse>* call;
//   absl::Status admitted;
//   auto* reactor = OpenParsedCall(gate, context, raw_request, raw_response, &call, &admitted);
//   ... if admitted.ok(): call->request(), call->response(), call->tenant() ...
//   reactor->Finish(call->Reply(status));
#ifndef EMBERT_RPC_PARSED_CALL_H_
#define EMBERT_RPC_PARSED_CALL_H_

#include <grpcpp/impl/codegen/proto_utils.h>
#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/proto_buffer_reader.h>
#include <grpcpp/support/proto_buffer_writer.h>

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "embert/rpc/server_support.h"
#include "google/protobuf/message.h"

namespace embert::rpc {

// The request metadata that carries the id of the session (embertd) or the
// episode (embert-sim) a call is about, so that a layer-7 balancer can hash
// on it and keep every call of one session on one replica (docs/api.md,
// "Session key").
inline constexpr char kSessionKeyMetadata[] = "x-embert-session";

// Checks the call's x-embert-session against the request: OK when the
// metadata is absent or the request has no string field `session_id` or
// `episode_id`; else INVALID_ARGUMENT unless it appears once and equals that
// field ("x-embert-session = "A" but session_id = "B"").
absl::Status CheckSessionKey(const grpc::ServerContextBase& context,
                             const google::protobuf::Message& request);

// Parses `raw` into `message`. INVALID_ARGUMENT when it does not parse:
// "the request (N bytes) does not parse as embert.v1.StepRequest: <reason>",
// the reason being protobuf's log line of the failure (e.g. a string field
// that is not UTF-8) when it wrote one.
absl::Status ParseRequest(const grpc::ByteBuffer& raw, google::protobuf::Message* message);

// Sends protobuf's log lines through spdlog, one line each as
// `event=protobuf_log level=... message="..."` (protobuf writes them to stderr
// in its own format otherwise), and keeps the last one of each thread for
// ParseRequest. Idempotent; both daemons call it before they serve.
void RouteProtobufLogs();

// The request and response of one call; the reactor owns it (CallGate::Open)
// until the call is done, so pointers to them stay valid for work that
// finishes the call later (a queued step, a render-thread task).
template <typename Request, typename Response>
class ParsedCall final : public CallState {
 public:
  // `raw_response` is gRPC's response buffer of the call.
  explicit ParsedCall(grpc::ByteBuffer* raw_response) : raw_response_(raw_response) {}

  absl::Status Parse(const grpc::ByteBuffer& raw) { return ParseRequest(raw, &request_); }

  const Request& request() const { return request_; }
  Response& response() { return response_; }
  // The tenant the call's token names ("" when the server takes no tokens).
  const std::string& tenant() const { return tenant_; }
  void set_tenant(std::string tenant) { tenant_ = std::move(tenant); }

  // The call's final status: `status`, with the response serialized into the
  // raw response buffer when it is OK.
  grpc::Status Reply(const absl::Status& status) {
    if (!status.ok()) return ToGrpcStatus(status);
    bool own_buffer = false;
    return grpc::SerializationTraits<Response>::Serialize(response_, raw_response_, &own_buffer);
  }

 private:
  grpc::ByteBuffer* const raw_response_;
  Request request_;
  Response response_;
  std::string tenant_;
};

// Opens a call through `gate` with a ParsedCall the reactor owns (*call),
// authenticates it (CallGate::Authenticate: the tenant goes to the call) and
// parses its request: *admitted is the gate's UNAVAILABLE, UNAUTHENTICATED,
// Parse's or CheckSessionKey's INVALID_ARGUMENT, or OK. A request is not
// parsed before its caller is known.
template <typename Request, typename Response>
grpc::ServerUnaryReactor* OpenParsedCall(CallGate& gate, const grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* raw_request, grpc::ByteBuffer* raw_response,
                                         ParsedCall<Request, Response>** call, absl::Status* admitted) {
  auto owned = std::make_unique<ParsedCall<Request, Response>>(raw_response);
  *call = owned.get();
  grpc::ServerUnaryReactor* reactor = gate.Open(admitted, std::move(owned));
  if (!admitted->ok()) return reactor;
  absl::StatusOr<std::string> tenant = gate.Authenticate(*context);
  if (!tenant.ok()) {
    *admitted = tenant.status();
    return reactor;
  }
  (*call)->set_tenant(*std::move(tenant));
  *admitted = (*call)->Parse(*raw_request);
  if (admitted->ok()) *admitted = CheckSessionKey(*context, (*call)->request());
  return reactor;
}

}  // namespace embert::rpc

#endif  // EMBERT_RPC_PARSED_CALL_H_
