#include "embert/server/server.h"

#include <malloc.h>

#include <algorithm>
#include <climits>
#include <utility>

#include "embert/rpc/parsed_call.h"
#include "embert/rpc/server_support.h"

namespace embert::server {
namespace {

// glibc keeps what closed sessions freed in its arenas (a 256-session soak held
// 205 MB after every session closed, 46 MB after malloc_trim; docs/benchmarks.md,
// Soak): hand it back to the system on the tick after the session count fell,
// and with the last session the model's step buffers too
void ReturnFreedMemory(const model::Model& model, int open_sessions, int* last_open) {
  if (open_sessions < *last_open) {
    if (open_sessions == 0) model.ReleaseScratch();
    malloc_trim(0);
  }
  *last_open = open_sessions;
}

}  // namespace

absl::StatusOr<std::unique_ptr<EmbertServer>> EmbertServer::Start(const ServerConfig& config,
                                                                  const model::Model& model) {
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  std::unique_ptr<EmbertServer> server(new EmbertServer());
  if (!config.auth_tokens_file.empty()) {
    absl::StatusOr<std::unique_ptr<rpc::Authenticator>> auth =
        rpc::Authenticator::Load(config.auth_tokens_file);
    if (!auth.ok()) return auth.status();
    server->auth_ = *std::move(auth);
  }
  server->service_ = std::make_unique<AgentService>(config, model);
  server->service_->calls().RequireTokens(server->auth_.get());
  if (absl::Status s = server->service_->OpenStateDir(); !s.ok()) return s;
  if (!config.metrics_listen.empty()) {
    auto metrics = rpc::MetricsEndpoint::Start(config.metrics_listen, server->service_->metrics());
    if (!metrics.ok()) return metrics.status();
    server->metrics_ = *std::move(metrics);
  }

  rpc::EnableHealthAndReflection();
  rpc::RouteProtobufLogs();
  grpc::ServerBuilder builder;
  // the transport limit is above max_message_bytes so that the service can
  // refuse oversized requests with INVALID_ARGUMENT and a clear message
  int64_t transport_limit = std::min<int64_t>(2 * config.max_message_bytes + (1 << 16), INT_MAX);
  builder.SetMaxReceiveMessageSize(static_cast<int>(transport_limit));
  // a full-size panorama (~0.75 MB) fits the first flow-control window
  builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4 << 20);
  builder.RegisterService(server->service_.get());
  auto started = rpc::StartServer(builder, config.listen, config.Security());
  if (!started.ok()) return started.status();
  server->server_ = std::move(started->server);
  server->addresses_ = std::move(started->addresses);

  // idle sessions are dropped within a quarter of a second of their deadline
  EmbertServer* raw = server.get();
  server->reaper_ =
      std::make_unique<rpc::PeriodicThread>(absl::Milliseconds(250), [raw, &model, last_open = 0]() mutable {
        raw->service_->ExpireIdleSessions();
        ReturnFreedMemory(model, raw->service_->registry().size(), &last_open);
      });
  if (!config.state_dir.empty() && config.durability == "interval") {
    server->syncer_ = std::make_unique<rpc::PeriodicThread>(absl::Milliseconds(config.durability_interval_ms),
                                                            [raw] { raw->service_->SyncStateDir(); });
  }
  return server;
}

absl::Status EmbertServer::ReloadTokens(int* tenants) {
  if (auth_ == nullptr) return absl::FailedPreconditionError("no auth_tokens_file is configured");
  return auth_->Reload(tenants);
}

EmbertServer::~EmbertServer() { Shutdown(absl::ZeroDuration()); }

int EmbertServer::Shutdown(absl::Duration grace) {
  if (shut_down_) return 0;
  shut_down_ = true;
  int unanswered = 0;
  // a server that never started listening (Start failed) has no calls
  if (server_ != nullptr) {
    // queued steps still run in the batcher while the calls drain
    unanswered = rpc::ShutdownInTwoPhases(*server_, service_->calls(), grace);
  }
  if (service_ != nullptr) service_->StopBatching();
  if (reaper_ != nullptr) reaper_->Stop();
  if (syncer_ != nullptr) syncer_->Stop();
  if (service_ != nullptr) service_->SyncStateDir();
  if (metrics_ != nullptr) metrics_->Stop();
  return unanswered;
}

}  // namespace embert::server
