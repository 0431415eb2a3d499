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
#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "service/episode.h"

namespace embert::sim_worker {

struct EpisodeEntry {
  std::string id;
  absl::Duration idle_timeout;
  absl::Time created;
  bool labels = false;  // attach ground-truth labels to detections

  absl::Mutex mu;  // held for the whole of a call on this episode
  std::unique_ptr<Episode> episode ABSL_GUARDED_BY(mu);

  // guarded by the registry's mutex
  absl::Time last_used;
  int busy = 0;  // calls in progress; a busy entry never expires
};

// Thread-safe.
class EpisodeRegistry {
 public:
  using Clock = std::function<absl::Time()>;
  explicit EpisodeRegistry(int max_episodes, Clock clock = [] { return absl::Now(); });

  // A free slot for an episode about to be built: RESOURCE_EXHAUSTED naming
  // max_episodes when full. Pair with Add() or Unreserve().
  absl::Status Reserve();
  void Unreserve();
  // Registers a built episode under a fresh 128-bit id, using its reservation.
  std::shared_ptr<EpisodeEntry> Add(std::unique_ptr<Episode> episode, absl::Duration idle_timeout,
                                    bool labels);

  // For a call: the entry marked busy and used now; NOT_FOUND (saying
  // "expired" when it did) for unknown ids. Pair with Release().
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Acquire(const std::string& id);
  void Release(EpisodeEntry& entry);

  absl::StatusOr<std::shared_ptr<EpisodeEntry>> Remove(const std::string& id);

  // Drops idle, non-busy episodes past their timeout; returns their ids.
  std::vector<std::string> ExpireIdle();

  int size() const;
  int max_episodes() const { return max_episodes_; }

 private:
  absl::Status NotFound(const std::string& id) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int max_episodes_;
  const Clock clock_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<EpisodeEntry>> episodes_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;
  std::deque<std::string> expired_order_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_set<std::string> expired_ ABSL_GUARDED_BY(mu_);
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_EPISODE_REGISTRY_H_
