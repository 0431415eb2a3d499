#include "embert/server/session_registry.h"

#include <algorithm>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "embert/rpc/server_support.h"

namespace embert::server {
namespace {

constexpr size_t kRememberExpired = 4096;

}  // namespace

SessionRegistry::SessionRegistry(Limits limits, Clock clock) : limits_(limits), clock_(std::move(clock)) {}

absl::StatusOr<std::shared_ptr<SessionEntry>> SessionRegistry::Create(NewSessionSpec spec) {
  auto entry = std::make_shared<SessionEntry>();
  int64_t bytes = static_cast<int64_t>(spec.session.bytes());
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
  absl::Time now = clock_();
  entry->created = now;
  entry->last_used = now;

  absl::MutexLock l(&mu_);
  if (!spec.id.empty() && sessions_.contains(spec.id)) {
    return absl::AlreadyExistsError(absl::StrCat("session_id = ", rpc::QuotedValue(spec.id),
                                                 " is already open (a retry of its CreateSession must repeat "
                                                 "the same request before the session's first step)"));
  }
  if (static_cast<int>(sessions_.size()) >= limits_.max_sessions) {
    return absl::ResourceExhaustedError(
        absl::StrCat("session limit reached: ", sessions_.size(),
                     " open sessions, max_sessions = ", limits_.max_sessions));
  }
  int64_t charge = std::max(bytes, largest_stepped_bytes_);
  if (total_bytes_ + charge > limits_.max_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("session memory limit reached: ", total_bytes_, " bytes held + ", charge,
                     " for a new session exceeds max_session_bytes = ", limits_.max_bytes));
  }
  // the tenant's own limits, within the server's
  const TenantUsage held = tenants_.contains(entry->tenant) ? tenants_[entry->tenant] : TenantUsage{};
  const std::string who = rpc::QuotedValue(entry->tenant);
  if (limits_.tenant_max_sessions > 0 && held.sessions >= limits_.tenant_max_sessions) {
    return absl::ResourceExhaustedError(
        absl::StrCat("tenant ", who, " holds ", held.sessions,
                     " open sessions, tenant_max_sessions = ", limits_.tenant_max_sessions));
  }
  if (limits_.tenant_max_bytes > 0 && held.bytes + charge > limits_.tenant_max_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("tenant ", who, " holds ", held.bytes, " bytes + ", charge,
                     " for a new session exceeds tenant_max_session_bytes = ", limits_.tenant_max_bytes));
  }
  entry->id = std::move(spec.id);
  while (entry->id.empty() || sessions_.contains(entry->id)) entry->id = rpc::NewRandomId();
  entry->accounted_bytes = charge;
  total_bytes_ += charge;
  TenantUsage& usage = tenants_[entry->tenant];
  usage.sessions++;
  usage.bytes += charge;
  sessions_[entry->id] = entry;
  return entry;
}

absl::Status SessionRegistry::Restore(std::shared_ptr<SessionEntry> entry) {
  int64_t bytes;
  {
    absl::MutexLock l(&entry->mu);
    bytes = static_cast<int64_t>(entry->session.bytes());
  }
  absl::MutexLock l(&mu_);
  if (sessions_.contains(entry->id)) {
    return absl::AlreadyExistsError(absl::StrCat("session ", entry->id, " is already open"));
  }
  entry->last_used = clock_();
  entry->accounted_bytes = bytes;
  total_bytes_ += bytes;
  largest_stepped_bytes_ = std::max(largest_stepped_bytes_, bytes);
  TenantUsage& usage = tenants_[entry->tenant];
  usage.sessions++;
  usage.bytes += bytes;
  sessions_[entry->id] = std::move(entry);
  return absl::OkStatus();
}

void SessionRegistry::Forget(const SessionEntry& e) {
  total_bytes_ -= e.accounted_bytes;
  TenantUsage& usage = tenants_[e.tenant];
  usage.sessions--;
  usage.bytes -= e.accounted_bytes;
}

absl::Status SessionRegistry::NotFound(const std::string& id, const std::string& tenant) const {
  // another tenant's expired id is as unknown as one never created
  if (auto it = expired_.find(id); it != expired_.end() && it->second == tenant) {
    return absl::NotFoundError(absl::StrCat("session ", id, " expired after its idle timeout"));
  }
  return absl::NotFoundError(absl::StrCat("session ", id, " not found (never created or closed)"));
}

absl::StatusOr<std::shared_ptr<SessionEntry>> SessionRegistry::Acquire(const std::string& id,
                                                                       const std::string& tenant) {
  absl::MutexLock l(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  it->second->pending++;
  it->second->last_used = clock_();
  return it->second;
}

void SessionRegistry::Release(SessionEntry& entry, int64_t bytes) {
  absl::MutexLock l(&mu_);
  entry.pending--;
  entry.last_used = clock_();
  if (bytes < 0) return;
  largest_stepped_bytes_ = std::max(largest_stepped_bytes_, bytes);
  TenantUsage& usage = tenants_[entry.tenant];
  usage.steps++;
  // only sessions still registered count towards the totals
  auto it = sessions_.find(entry.id);
  if (it != sessions_.end() && it->second.get() == &entry) {
    total_bytes_ += bytes - entry.accounted_bytes;
    usage.bytes += bytes - entry.accounted_bytes;
    entry.accounted_bytes = bytes;
  }
}

absl::StatusOr<std::shared_ptr<SessionEntry>> SessionRegistry::Find(const std::string& id,
                                                                    const std::string& tenant,
                                                                    absl::Duration* idle) {
  absl::MutexLock l(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  if (idle != nullptr) *idle = clock_() - it->second->last_used;
  return it->second;
}

absl::StatusOr<std::shared_ptr<SessionEntry>> SessionRegistry::Remove(const std::string& id,
                                                                      const std::string& tenant) {
  absl::MutexLock l(&mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  std::shared_ptr<SessionEntry> entry = std::move(it->second);
  sessions_.erase(it);
  Forget(*entry);
  return entry;
}

void SessionRegistry::RememberExpired(const SessionEntry& e) {
  expired_order_.push_back(e.id);
  expired_[e.id] = e.tenant;
  if (expired_order_.size() > kRememberExpired) {
    expired_.erase(expired_order_.front());
    expired_order_.pop_front();
  }
}

std::vector<std::string> SessionRegistry::ExpireIdle() {
  std::vector<std::string> gone;
  absl::MutexLock l(&mu_);
  absl::Time now = clock_();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    const SessionEntry& e = *it->second;
    if (e.pending == 0 && now - e.last_used >= e.idle_timeout) {
      gone.push_back(it->first);
      Forget(e);
      RememberExpired(e);
      sessions_.erase(it++);
    } else {
      ++it;
    }
  }
  return gone;
}

int SessionRegistry::size() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(sessions_.size());
}

int64_t SessionRegistry::bytes() const {
  absl::MutexLock l(&mu_);
  return total_bytes_;
}

absl::flat_hash_map<std::string, TenantUsage> SessionRegistry::Usage() const {
  absl::MutexLock l(&mu_);
  return tenants_;
}

}  // namespace embert::server
