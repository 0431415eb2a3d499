// embert.v1.Simulator on the gRPC callback API. Calls that build or render
// (CreateEpisode, Act, GetObservation) run on the render pool; the rest run
// on gRPC's threads. Requests are validated before any state changes. The
// methods are raw (ByteBuffer) ones that parse their requests themselves
// (rpc::ParsedCall): a request that does not parse is INVALID_ARGUMENT with a
// message, not gRPC's bare UNIMPLEMENTED.
#ifndef EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_
#define EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "embert/rpc/metrics.h"
#include "embert/rpc/parsed_call.h"
#include "embert/rpc/server_support.h"
#include "embert/v1/sim.grpc.pb.h"
#include "service/episode_journal.h"
#include "service/episode_registry.h"
#include "service/observation.h"
#include "service/render_pool.h"
#include "service/task_catalog.h"

namespace embert::sim_worker {

struct SimServiceConfig {
  std::string alfred_root;
  int max_episodes = 64;
  int idle_timeout_s = 600;     // default and maximum per-episode idle timeout
  int tenant_max_episodes = 0;  // most episodes one tenant holds; 0: max_episodes
  std::string state_dir;        // durable episodes (episode_journal.h); "" keeps them in memory only
};

// Counters since start-up (for logs, tests and the metrics).
struct SimServiceStats {
  std::atomic<uint64_t> episodes_created{0}, episodes_closed{0}, episodes_expired{0};
  std::atomic<uint64_t> invalid_requests{0};
  std::atomic<uint64_t> acts_replayed{0};  // retried Acts answered from the stored response
  // calls whose deadline passed, or that were cancelled, before a render thread took them
  std::atomic<uint64_t> calls_abandoned{0};
  std::atomic<uint64_t> episodes_restored{0}, state_write_errors{0};
};

// Every method of embert.v1.Simulator as a raw callback method.
using RawSimulatorService = v1::Simulator::WithRawCallbackMethod_ListTasks<
    v1::Simulator::WithRawCallbackMethod_CreateEpisode<v1::Simulator::WithRawCallbackMethod_Act<
        v1::Simulator::WithRawCallbackMethod_GetObservation<v1::Simulator::WithRawCallbackMethod_CloseEpisode<
            v1::Simulator::WithRawCallbackMethod_GetExpertAction<v1::Simulator::Service>>>>>>;

class SimulatorService final : public RawSimulatorService {
 public:
  // `pool` must outlive the service.
  SimulatorService(const SimServiceConfig& config, RenderPool* pool);

  // Each parses its request (v1::ListTasksRequest, ...) from `request` and
  // serializes its response (v1::ListTasksResponse, ...) into `response`.
  grpc::ServerUnaryReactor* ListTasks(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* CreateEpisode(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Act(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetObservation(grpc::CallbackServerContext* context,
                                           const grpc::ByteBuffer* request,
                                           grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* CloseEpisode(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetExpertAction(grpc::CallbackServerContext* context,
                                            const grpc::ByteBuffer* request,
                                            grpc::ByteBuffer* response) override;

  // Opens config.state_dir's journal (`sync`: fdatasync each record); nothing without one.
  absl::Status OpenStateDir(bool sync);
  // Rebuilds the journal's episodes by replay on `slot` (a render thread),
  // each logged as event=episode_restored or event=episode_dropped; how many.
  // Once, before serving.
  int RestoreEpisodes(RenderSlot& slot);

  // Drops idle episodes; the server's reaper calls it.
  void ExpireIdleEpisodes();

  // Every call passes it; shutdown closes it first (rpc::CallGate).
  rpc::CallGate& calls() { return calls_; }

  const SimServiceStats& stats() const { return stats_; }
  EpisodeRegistry& registry() { return registry_; }
  // Every embert_sim_* metric (docs/operations.md, Metrics); it lives as long as the service.
  const rpc::MetricRegistry& metrics() const { return metrics_; }

 private:
  // the methods, in the order of calls_by_method_
  enum class Method { kListTasks, kCreateEpisode, kAct, kGetObservation, kCloseEpisode, kGetExpertAction };

  // Counts and logs a refusal.
  void RecordRefusal(const absl::Status& status);
  // Finishes `reactor` with `status` and `call`'s response, counting the call
  // by method and code and a refusal.
  template <typename Call>
  void Finish(grpc::ServerUnaryReactor* reactor, Call* call, const absl::Status& status, Method method) {
    calls_by_method_[static_cast<size_t>(method)]->Record(status.code());
    RecordRefusal(status);
    reactor->Finish(call->Reply(status));
  }
  // DEADLINE_EXCEEDED or CANCELLED when the call no longer waits for its
  // answer at `now` (it has waited in the render queue since `queued_at`).
  static absl::Status Abandoned(const grpc::CallbackServerContext& context, absl::Time queued_at,
                                absl::Time now);
  // Observe() (observation.h), its render and perception times counted.
  absl::Status ObserveTimed(Episode& episode, RenderSlot& slot, const ObserveOptions& options,
                            v1::Observation* out);
  // Admits, authenticates and parses the call and queues `work` (request,
  // the caller's tenant, response, render slot, the time it waited for a
  // render thread) on the render pool, whose status finishes it.
  template <typename Request, typename Response>
  grpc::ServerUnaryReactor* OnRenderThread(
      Method method, grpc::CallbackServerContext* context, const grpc::ByteBuffer* raw,
      grpc::ByteBuffer* raw_response,
      std::function<absl::Status(const Request&, const std::string& tenant, Response*, RenderSlot&,
                                 absl::Duration queued)>
          work);
  // Each acts for `tenant` (rpc/auth.h) and sees only its episodes.
  absl::Status DoCloseEpisode(const v1::CloseEpisodeRequest& r, const std::string& tenant,
                              v1::CloseEpisodeResponse* out);
  absl::Status DoListTasks(const v1::ListTasksRequest& r, v1::ListTasksResponse* out);
  absl::Status DoCreateEpisode(const v1::CreateEpisodeRequest& r, const std::string& tenant, RenderSlot& slot,
                               v1::CreateEpisodeResponse* out);
  absl::Status DoAct(const v1::ActRequest& r, const std::string& tenant, RenderSlot& slot,
                     v1::ActResponse* out);
  // A retry of a CreateEpisode whose answer was lost: true, with the first
  // answer in *out, when `r` proposes the id of `tenant`'s open episode, is
  // the request that created it, and the episode has had no Act.
  bool AnswerRetriedCreate(const v1::CreateEpisodeRequest& r, const std::string& tenant,
                           v1::CreateEpisodeResponse* out);
  // Builds and registers an episode (under `id`, or a fresh one when empty)
  // with its first observation; the caller holds a reservation.
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> OpenEpisode(const v1::CreateEpisodeRequest& r,
                                                            sim::ReplayEpisode task,
                                                            const std::string& tenant, const std::string& id,
                                                            RenderSlot& slot, v1::CreateEpisodeResponse* out);
  // The task a CreateEpisode names; NOT_FOUND or INVALID_ARGUMENT naming it.
  absl::StatusOr<sim::ReplayEpisode> LoadTask(const v1::CreateEpisodeRequest& r);
  // Applies one action to `entry` (its mutex held) and observes; the answer is kept for a retry.
  absl::Status ApplyAct(EpisodeEntry& entry, const v1::ActRequest& r, RenderSlot& slot, v1::ActResponse* out)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(entry.mu);
  absl::Status DoGetObservation(const v1::GetObservationRequest& r, const std::string& tenant,
                                RenderSlot& slot, v1::Observation* out);
  absl::Status DoGetExpertAction(const v1::GetExpertActionRequest& r, const std::string& tenant,
                                 v1::GetExpertActionResponse* out);

  const SimServiceConfig config_;
  RenderPool* const pool_;
  rpc::CallGate calls_;
  rpc::MetricRegistry metrics_;                                       // before everything that adds to it
  std::array<std::unique_ptr<rpc::MethodCalls>, 6> calls_by_method_;  // embert_sim_rpcs_total, by Method
  rpc::CounterFamily& actions_;                                       // {outcome}
  rpc::Histogram& render_seconds_;
  rpc::Histogram& perception_seconds_;
  rpc::Histogram& render_queue_seconds_;
  TaskCatalog catalog_;
  EpisodeRegistry registry_;
  SimServiceStats stats_;
  std::unique_ptr<EpisodeJournal> journal_;  // null without a state_dir
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_
