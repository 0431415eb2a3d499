// The open sessions of embertd: unguessable ids, idle expiry, and capacity
// limits by count and by bytes (rpc::IdleRegistry with sessions in it).
#ifndef EMBERT_SERVER_SESSION_REGISTRY_H_
#define EMBERT_SERVER_SESSION_REGISTRY_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "embert/model/model.h"
#include "embert/policy/policy.h"
#include "embert/rpc/idle_registry.h"
#include "embert/v1/agent.pb.h"

namespace embert::server {

// One open session. The registry (rpc/idle_registry.h) keeps the id, the
// tenant, the idle clock and the charge; `mu` guards the model state, which
// the batch worker steps and GetSession reads.
struct SessionEntry : rpc::IdleEntry {
  std::string goal;
  std::vector<std::string> instructions;             // as the model uses them, "stop." included
  std::shared_ptr<const policy::StepPolicy> policy;  // the session's rules (its preset and overrides)
  v1::SessionOptions options;                        // as created: what rebuilds `policy` at a restore

  mutable absl::Mutex mu;
  model::Session session ABSL_GUARDED_BY(mu);
  policy::PolicyState policy_state ABSL_GUARDED_BY(mu);  // steps taken: policy_state.steps
  // the response of the session's last step, for a retry of it (StepRequest.step)
  std::shared_ptr<const v1::StepResponse> last_response ABSL_GUARDED_BY(mu);
};

// What CreateSession hands to the registry.
struct NewSessionSpec {
  model::Session session;
  std::string goal;
  std::vector<std::string> instructions;
  std::shared_ptr<const policy::StepPolicy> policy;
  v1::SessionOptions options;
  absl::Duration idle_timeout;
  std::string tenant;
  std::string id;  // the client's proposal (CreateSessionRequest.session_id); empty: a fresh one
};

// What one tenant holds (SessionRegistry::Usage).
struct TenantUsage {
  int sessions = 0;
  int64_t bytes = 0;
  uint64_t steps = 0;  // steps run since start-up, closed sessions' included
};

// embertd's rpc::IdleRegistry: the limits are max_sessions and
// max_session_bytes, the server's and each tenant's; a session is charged its
// model state's bytes. Thread-safe. Another tenant's id is NOT_FOUND, the
// same answer as for an id that never existed.
class SessionRegistry {
 public:
  struct Limits {
    int max_sessions = 1024;
    int64_t max_bytes = int64_t{16} << 30;
    int tenant_max_sessions = 0;   // per tenant; 0: max_sessions
    int64_t tenant_max_bytes = 0;  // per tenant; 0: max_bytes
  };
  using Clock = rpc::IdleRegistryCore::Clock;

  explicit SessionRegistry(
      Limits limits, Clock clock = [] { return absl::Now(); });

  // Registers spec.tenant's session under spec.id, or a fresh 128-bit random
  // id when that is empty; ALREADY_EXISTS when spec.id is open already.
  // RESOURCE_EXHAUSTED, naming the limit, if the session count or the byte
  // total, the server's or the tenant's, would pass its limit; a new session
  // is charged at least the largest size a stepped session has reached, so
  // that steady-state growth stays inside the limit.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Create(NewSessionSpec spec);

  // Registers a session restored from the state_dir under its own id
  // (`entry` complete but for the registry's bookkeeping), used now. The
  // limits are not checked: the session was admitted before the restart.
  // ALREADY_EXISTS for an id already registered.
  absl::Status Restore(std::shared_ptr<SessionEntry> entry);

  // For a step of `tenant`: the entry, marked busy (never expired while busy)
  // and used now. NOT_FOUND for unknown, closed or expired ids and other
  // tenants'. Pair with Release().
  absl::StatusOr<std::shared_ptr<SessionEntry>> Acquire(const std::string& id, const std::string& tenant) {
    return sessions_.Acquire(id, tenant);
  }
  // Ends a step: marks the entry used now and charges `bytes` for it
  // (bytes < 0: the step did not run, the charge stays).
  void Release(SessionEntry& entry, int64_t bytes) { sessions_.Release(entry, bytes); }

  // For reads: the entry and, in *idle, how long it has gone without a step
  // or creation. Reading does not count as use.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Find(const std::string& id, const std::string& tenant,
                                                     absl::Duration* idle = nullptr) {
    return sessions_.Find(id, tenant, idle);
  }

  // Removes the session; steps already acquired still complete.
  absl::StatusOr<std::shared_ptr<SessionEntry>> Remove(const std::string& id, const std::string& tenant) {
    return sessions_.Remove(id, tenant);
  }

  // Drops sessions idle for their timeout or longer and not busy; returns their ids.
  std::vector<std::string> ExpireIdle() { return sessions_.ExpireIdle(); }

  int size() const { return sessions_.size(); }
  int64_t bytes() const { return sessions_.bytes(); }
  // What each tenant holds; a tenant appears once it has held a session.
  absl::flat_hash_map<std::string, TenantUsage> Usage() const;

 private:
  rpc::IdleRegistry<SessionEntry> sessions_;
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_SESSION_REGISTRY_H_
