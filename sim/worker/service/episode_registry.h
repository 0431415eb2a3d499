// The open episodes of embert-sim: unguessable ids, a count limit and idle
// expiry. Each entry's mutex serialises the calls on that episode, so one
// episode's steps apply in order while different episodes run concurrently.
#ifndef EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_
#define EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "embert/v1/sim.pb.h"
#include "service/episode.h"

namespace embert::sim_worker {

struct EpisodeEntry {
  std::string id;
  std::string tenant;  // who created it (rpc/auth.h); "" without tokens
  absl::Duration idle_timeout;
  absl::Time created;
  bool labels = false;  // attach ground-truth labels to detections

  absl::Mutex mu;  // held for the whole of a call on this episode
  std::unique_ptr<Episode> episode ABSL_GUARDED_BY(mu);
  // the response of the last Act, for a retry of it (ActRequest.step)
  std::unique_ptr<v1::ActResponse> last_act ABSL_GUARDED_BY(mu);
  // the CreateEpisode request and its answer, for a retry of it; until the first Act
  std::unique_ptr<v1::CreateEpisodeRequest> created_by ABSL_GUARDED_BY(mu);
  std::unique_ptr<v1::CreateEpisodeResponse> first_answer ABSL_GUARDED_BY(mu);

  // guarded by the registry's mutex
  absl::Time last_used;
  int busy = 0;  // calls in progress; a busy entry never expires
};

// Thread-safe. Every episode belongs to a tenant; another tenant's id is
// NOT_FOUND, the same answer as an id that never existed.
class EpisodeRegistry {
 public:
  using Clock = std::function<absl::Time()>;
  // tenant_max_episodes: most episodes one tenant holds (0: max_episodes).
  explicit EpisodeRegistry(
      int max_episodes, int tenant_max_episodes = 0, Clock clock = [] { return absl::Now(); });

  // A free slot for `tenant`'s episode about to be built: RESOURCE_EXHAUSTED
  // naming max_episodes or tenant_max_episodes when full. Pair with Add() or
  // Unreserve().
  absl::Status Reserve(const std::string& tenant);
  void Unreserve(const std::string& tenant);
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
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Acquire(const std::string& id, const std::string& tenant);
  void Release(EpisodeEntry& entry);

  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Remove(const std::string& id, const std::string& tenant);

  // Drops idle, non-busy episodes past their timeout; returns their ids.
  std::vector<std::string> ExpireIdle();

  int size() const;
  int max_episodes() const { return max_episodes_; }
  // Open episodes by tenant (reservations included).
  absl::flat_hash_map<std::string, int> TenantCounts() const;

 private:
  absl::Status NotFound(const std::string& id, const std::string& tenant) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Forget(const EpisodeEntry& e) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int max_episodes_;
  const int tenant_max_episodes_;
  const Clock clock_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<EpisodeEntry>> episodes_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;
  absl::flat_hash_map<std::string, int> tenant_count_ ABSL_GUARDED_BY(mu_);  // episodes + reservations
  std::deque<std::string> expired_order_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, std::string> expired_ ABSL_GUARDED_BY(mu_);  // id -> tenant
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_
