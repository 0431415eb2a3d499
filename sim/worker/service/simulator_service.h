// embert.v1.Simulator on the gRPC callback API. Calls that build or render
// (CreateEpisode, Act, GetObservation) run on the render pool; the rest run
// on gRPC's threads. Requests are validated before any state changes.
#ifndef EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_
#define EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "embert/rpc/server_support.h"
#include "embert/v1/sim.grpc.pb.h"
#include "service/episode_registry.h"
#include "service/render_pool.h"
#include "service/task_catalog.h"

namespace embert::sim_worker {

struct SimServiceConfig {
  std::string alfred_root;
  int max_episodes = 64;
  int idle_timeout_s = 600;  // default and maximum per-episode idle timeout
};

// Counters since start-up (for logs and tests).
struct SimServiceStats {
  std::atomic<uint64_t> episodes_created{0}, episodes_closed{0}, episodes_expired{0};
  std::atomic<uint64_t> steps{0}, failed_steps{0}, invalid_requests{0};
};

class SimulatorService final : public v1::Simulator::CallbackService {
 public:
  // `pool` must outlive the service.
  SimulatorService(const SimServiceConfig& config, RenderPool* pool);

  grpc::ServerUnaryReactor* ListTasks(grpc::CallbackServerContext* context,
                                      const v1::ListTasksRequest* request,
                                      v1::ListTasksResponse* response) override;
  grpc::ServerUnaryReactor* CreateEpisode(grpc::CallbackServerContext* context,
                                          const v1::CreateEpisodeRequest* request,
                                          v1::CreateEpisodeResponse* response) override;
  grpc::ServerUnaryReactor* Act(grpc::CallbackServerContext* context,
                                const v1::ActRequest* request,
                                v1::ActResponse* response) override;
  grpc::ServerUnaryReactor* GetObservation(grpc::CallbackServerContext* context,
                                           const v1::GetObservationRequest* request,
                                           v1::Observation* response) override;
  grpc::ServerUnaryReactor* CloseEpisode(grpc::CallbackServerContext* context,
                                         const v1::CloseEpisodeRequest* request,
                                         v1::CloseEpisodeResponse* response) override;
  grpc::ServerUnaryReactor* GetExpertAction(grpc::CallbackServerContext* context,
                                            const v1::GetExpertActionRequest* request,
                                            v1::GetExpertActionResponse* response) override;

  // Drops idle episodes; the server's reaper calls it.
  void ExpireIdleEpisodes();

  // Every call passes it; shutdown closes it first (rpc::CallGate).
  rpc::CallGate& calls() { return calls_; }

  const SimServiceStats& stats() const { return stats_; }
  EpisodeRegistry& registry() { return registry_; }

 private:
  void Finish(grpc::ServerUnaryReactor* reactor, const absl::Status& status);
  // Admits the call (calls_) and queues `work` on the render pool, whose
  // status finishes it; `queued`: the time it waited for a render thread.
  grpc::ServerUnaryReactor* OnRenderThread(
      const std::function<absl::Status(RenderSlot&, absl::Duration queued)>& work);
  absl::Status DoListTasks(const v1::ListTasksRequest& r, v1::ListTasksResponse* out);
  absl::Status DoCreateEpisode(const v1::CreateEpisodeRequest& r, RenderSlot& slot,
                               v1::CreateEpisodeResponse* out);
  absl::Status DoAct(const v1::ActRequest& r, RenderSlot& slot, v1::ActResponse* out);
  absl::Status DoGetObservation(const v1::GetObservationRequest& r, RenderSlot& slot,
                                v1::Observation* out);
  absl::Status DoGetExpertAction(const v1::GetExpertActionRequest& r,
                                 v1::GetExpertActionResponse* out);

  const SimServiceConfig config_;
  RenderPool* const pool_;
  rpc::CallGate calls_;
  TaskCatalog catalog_;
  EpisodeRegistry registry_;
  SimServiceStats stats_;
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_SIMULATOR_SERVICE_H_
