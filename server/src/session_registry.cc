#include "embert/server/session_registry.h"

#include <utility>

namespace embert::server {
namespace {

rpc::IdleRegistryNames SessionNames() {
  return {"session", "sessions",
          "a retry of its CreateSession must repeat the same request before the session's first step"};
}

}  // namespace

SessionRegistry::SessionRegistry(Limits limits, Clock clock)
    : sessions_(SessionNames(),
                {limits.max_sessions, limits.max_bytes, limits.tenant_max_sessions, limits.tenant_max_bytes},
                std::move(clock)) {}

absl::StatusOr<std::shared_ptr<SessionEntry>> SessionRegistry::Create(NewSessionSpec spec) {
  auto entry = std::make_shared<SessionEntry>();
  const auto bytes = static_cast<int64_t>(spec.session.bytes());
  entry->goal = std::move(spec.goal);
  entry->instructions = std::move(spec.instructions);
  entry->policy = std::move(spec.policy);
  entry->idle_timeout = spec.idle_timeout;
  entry->tenant = std::move(spec.tenant);
  entry->options = std::move(spec.options);
  {
    absl::MutexLock l(&entry->mu);
    entry->session = std::move(spec.session);
    if (entry->policy != nullptr) {
      entry->policy_state = entry->policy->NewState(entry->goal, entry->instructions);
    }
  }
  return sessions_.Insert(std::move(entry), bytes, spec.id);
}

absl::Status SessionRegistry::Restore(std::shared_ptr<SessionEntry> entry) {
  int64_t bytes;
  {
    absl::MutexLock l(&entry->mu);
    bytes = static_cast<int64_t>(entry->session.bytes());
  }
  return sessions_.Restore(std::move(entry), bytes);
}

absl::flat_hash_map<std::string, TenantUsage> SessionRegistry::Usage() const {
  absl::flat_hash_map<std::string, TenantUsage> out;
  for (const auto& [tenant, u] : sessions_.Usage()) out[tenant] = {u.entries, u.bytes, u.uses};
  return out;
}

}  // namespace embert::server
