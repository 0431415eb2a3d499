// The open episodes of embert-sim: unguessable ids, a count limit and idle
// expiry (rpc::IdleRegistry with episodes in it). Each entry's mutex
// serialises the calls on that episode, so one episode's steps apply in order
// while different episodes run concurrently.
#ifndef EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_
#define EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "embert/rpc/idle_registry.h"
#include "embert/v1/sim.pb.h"
#include "service/episode.h"

namespace embert::sim_worker {

// One open episode; the registry keeps the id, the tenant and the idle clock.
struct EpisodeEntry : rpc::IdleEntry {
  bool labels = false;  // attach ground-truth labels to detections

  absl::Mutex mu;  // held for the whole of a call on this episode
  std::unique_ptr<Episode> episode ABSL_GUARDED_BY(mu);
  // the response of the last Act, for a retry of it (ActRequest.step)
  std::unique_ptr<v1::ActResponse> last_act ABSL_GUARDED_BY(mu);
  // the CreateEpisode request and its answer, for a retry of it; until the first Act
  std::unique_ptr<v1::CreateEpisodeRequest> created_by ABSL_GUARDED_BY(mu);
  std::unique_ptr<v1::CreateEpisodeResponse> first_answer ABSL_GUARDED_BY(mu);
};

// Thread-safe. Every episode belongs to a tenant; another tenant's id is
// NOT_FOUND, the same answer as an id that never existed. Episodes are not
// charged bytes: the limits are max_episodes and tenant_max_episodes.
class EpisodeRegistry {
 public:
  using Clock = rpc::IdleRegistryCore::Clock;
  // tenant_max_episodes: most episodes one tenant holds (0: max_episodes).
  explicit EpisodeRegistry(
      int max_episodes, int tenant_max_episodes = 0, Clock clock = [] { return absl::Now(); });

  // A free slot for `tenant`'s episode about to be built: RESOURCE_EXHAUSTED
  // naming max_episodes or tenant_max_episodes when full. Pair with Add() or
  // Unreserve().
  absl::Status Reserve(const std::string& tenant) { return episodes_.Reserve(tenant).status(); }
  void Unreserve(const std::string& tenant) { episodes_.Unreserve({tenant, 0}); }
  // Registers a built episode of `tenant` under `id` (a fresh 128-bit one
  // when empty; a proposed or restored episode's own otherwise), using its
  // reservation; ALREADY_EXISTS, the reservation kept, when `id` is open.
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Add(const std::string& tenant,
                                                    std::unique_ptr<Episode> episode,
                                                    absl::Duration idle_timeout, bool labels,
                                                    const std::string& id = "");

  // For a call of `tenant`: the entry marked busy and used now; NOT_FOUND
  // (saying "expired" when it did) for unknown ids and other tenants'. Pair
  // with Release().
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Acquire(const std::string& id, const std::string& tenant) {
    return episodes_.Acquire(id, tenant);
  }
  void Release(EpisodeEntry& entry) { episodes_.Release(entry); }

  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Remove(const std::string& id, const std::string& tenant) {
    return episodes_.Remove(id, tenant);
  }

  // Drops non-busy episodes idle for their timeout or longer; returns their ids.
  std::vector<std::string> ExpireIdle() { return episodes_.ExpireIdle(); }

  int size() const { return episodes_.size(); }

 private:
  rpc::IdleRegistry<EpisodeEntry> episodes_;
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_
