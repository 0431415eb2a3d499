#include "embert/server/server.h"

#include <malloc.h>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <utility>

namespace embert::server {
namespace {

// what the reaper saw of the sessions and of malloc at its last trim
struct TrimWatch {
  uint64_t ended = 0;      // sessions closed or expired
  size_t peak_in_use = 0;  // malloc's bytes in use in its arenas, the most since
};

// a fall in the bytes in use, with no call in flight, that is worth a trim
constexpr size_t kTrimAfterFreed = 1 << 20;

// glibc keeps what is freed in its arenas resident until malloc_trim
// (docs/benchmarks.md, Soak): hand it back to the system on the tick after
// sessions ended, with the last one the model's step buffers too. `ended`
// counts closes and expiries, so a session shorter than a tick, which no tick
// saw open, counts as well. What a client's closing connection frees comes
// after its sessions ended, often after that tick: so also trim on a tick
// with no call in flight once the bytes in use fell kTrimAfterFreed below
// their peak since the last trim.
void ReturnFreedMemory(const model::Model& model, uint64_t ended, int open_sessions, int calls_in_flight,
                       TrimWatch* watch) {
  const size_t in_use = mallinfo2().uordblks;
  watch->peak_in_use = std::max(watch->peak_in_use, in_use);
  const bool sessions_ended = ended != watch->ended;
  const bool freed_while_idle = calls_in_flight == 0 && watch->peak_in_use - in_use >= kTrimAfterFreed;
  if (!sessions_ended && !freed_while_idle) return;
  watch->ended = ended;
  if (open_sessions == 0) model.ReleaseScratch();
  // taken before the trim: what other threads free while it runs, after it
  // passed their arena, is a fall that the next tick trims
  watch->peak_in_use = mallinfo2().uordblks;
  malloc_trim(0);
}

void ConfigureBuilder(const ServerConfig& config, grpc::ServerBuilder& builder) {
  // the transport limit is above max_message_bytes so that the service can
  // refuse oversized requests with INVALID_ARGUMENT and a clear message
  int64_t transport_limit = std::min<int64_t>(2 * config.max_message_bytes + (1 << 16), INT_MAX);
  builder.SetMaxReceiveMessageSize(static_cast<int>(transport_limit));
  // a full-size panorama (~0.75 MB) fits the first flow-control window
  builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4 << 20);
}

}  // namespace

int FixMmapThreshold() {
  if (std::getenv("MALLOC_MMAP_THRESHOLD_") != nullptr) return 0;
  constexpr int kThreshold = 128 << 10;  // glibc's default, as a fixed value
  return mallopt(M_MMAP_THRESHOLD, kThreshold) == 1 ? kThreshold : 0;
}

EmbertServer::EmbertServer()
    : daemon_({/*drained=*/[this] {
                 // queued steps still run in the batcher while the calls drain
                 if (service_ != nullptr) service_->StopBatching();
               },
               /*stopped=*/
               [this] {
                 if (service_ != nullptr) service_->SyncStateDir();
               }}) {}

EmbertServer::~EmbertServer() { Shutdown(absl::ZeroDuration()); }

absl::StatusOr<std::unique_ptr<EmbertServer>> EmbertServer::Start(const ServerConfig& config,
                                                                  const model::Model& model) {
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  std::unique_ptr<EmbertServer> server(new EmbertServer());
  if (absl::Status s = server->daemon_.LoadTokens(config.auth_tokens_file); !s.ok()) return s;
  server->service_ = std::make_unique<AgentService>(config, model);
  AgentService& service = *server->service_;
  if (absl::Status s = service.OpenStateDir(); !s.ok()) return s;
  auto configure = [&config](grpc::ServerBuilder& builder) { ConfigureBuilder(config, builder); };
  if (absl::Status s = server->daemon_.Serve(config.Serving(),
                                             {&service, &service.calls(), &service.metrics(), configure});
      !s.ok()) {
    return s;
  }
  server->StartPeriodicWork(config, model);
  return server;
}

void EmbertServer::StartPeriodicWork(const ServerConfig& config, const model::Model& model) {
  AgentService* service = service_.get();
  // idle sessions are dropped within a quarter of a second of their deadline
  daemon_.Every(absl::Milliseconds(250), [service, &model, watch = TrimWatch{}]() mutable {
    service->ExpireIdleSessions();
    // read before the open count: a session ending in between is seen next tick
    const uint64_t ended = service->sessions_ended();
    ReturnFreedMemory(model, ended, service->registry().size(), service->calls().in_flight(), &watch);
  });
  if (!config.state_dir.empty() && config.durability == "interval") {
    daemon_.Every(absl::Milliseconds(config.durability_interval_ms), [service] { service->SyncStateDir(); });
  }
}

}  // namespace embert::server
