// The open sessions of embertd: unguessable ids, idle expiry, and capacity
// limits by count and by bytes.
#ifndef EMBERT_SERVER_SESSION_REGISTRY_H_
#define EMBERT_SERVER_SESSION_REGISTRY_H_

#include <cstdint>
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
#include "embert/model/model.h"
#include "embert/policy/policy.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

// One open session. The registry owns the bookkeeping; `mu` guards the model
// state, which the batch worker steps and GetSession reads.
struct SessionEntry {
  std::string id;
  std::string goal;
  std::vector<std::string> instructions;  // as the model uses them, "stop." included
  std::shared_ptr<const policy::StepPolicy> policy;  // the session's rules (its preset and overrides)
  absl::Duration idle_timeout;
  absl::Time created;

  mutable absl::Mutex mu;
  model::Session session ABSL_GUARDED_BY(mu);
  policy::PolicyState policy_state ABSL_GUARDED_BY(mu);  // steps taken: policy_state.steps
  // the response of the session's last step, for a retry of it (StepRequest.step)
  std::shared_ptr<const v1::StepResponse> last_response ABSL_GUARDED_BY(mu);

  // guarded by the registry's mutex
  absl::Time last_used;
  int pending = 0;            // steps acquired and not yet released
  int64_t accounted_bytes = 0;
};

// What CreateSession hands to the registry.
struct NewSessionSpec {
  model::Session session;
  std::string goal;
  std::vector<std::string> instructions;
  std::shared_ptr<const policy::StepPolicy> policy;
  absl::Duration idle_timeout;
};

// Thread-safe.
class SessionRegistry {
 public:
  struct Limits {
    int max_sessions = 1024;
    int64_t max_bytes = int64_t{16} << 30;
  };
  using Clock = std::function<absl::Time()>;

  explicit SessionRegistry(Limits limits, Clock clock = [] { return absl::Now(); });

  // Registers a session under a fresh 128-bit random id. RESOURCE_EXHAUSTED,
  // naming the limit, if the session count or the byte total would pass its
  // limit; a new session is charged at least the largest size a stepped
  // session has reached, so that steady-state growth stays inside the limit.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Create(NewSessionSpec spec);

  // For a step: the entry, marked busy (never expired while busy) and used now.
  // NOT_FOUND for unknown, closed or expired ids. Pair with Release().
  absl::StatusOr<std::shared_ptr<SessionEntry>> Acquire(const std::string& id);
  // Ends a step: marks the entry used now and charges `bytes` for it
  // (bytes < 0: the step did not run, the charge stays).
  void Release(SessionEntry& entry, int64_t bytes);

  // For reads: the entry and, in *idle, how long it has gone without a step
  // or creation. Reading does not count as use.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Find(const std::string& id,
                                                     absl::Duration* idle = nullptr);

  // Removes the session; steps already acquired still complete.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Remove(const std::string& id);

  // Drops sessions idle past their timeout and not busy; returns their ids.
  std::vector<std::string> ExpireIdle();

  int size() const;
  int64_t bytes() const;
  const Limits& limits() const { return limits_; }

 private:
  absl::Status NotFound(const std::string& id) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void RememberExpired(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Limits limits_;
  const Clock clock_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<SessionEntry>> sessions_ ABSL_GUARDED_BY(mu_);
  int64_t total_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t largest_stepped_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  // recently expired ids, so that NOT_FOUND can say why
  std::deque<std::string> expired_order_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_set<std::string> expired_ ABSL_GUARDED_BY(mu_);
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_SESSION_REGISTRY_H_
