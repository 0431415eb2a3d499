#include "service/episode_registry.h"

#include <cstdlib>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "embert/rpc/server_support.h"

namespace embert::sim_worker {
namespace {

constexpr size_t kRememberExpired = 4096;

}  // namespace

EpisodeRegistry::EpisodeRegistry(int max_episodes, int tenant_max_episodes, Clock clock)
    : max_episodes_(max_episodes),
      tenant_max_episodes_(tenant_max_episodes > 0 ? tenant_max_episodes : max_episodes),
      clock_(std::move(clock)) {}

absl::Status EpisodeRegistry::Reserve(const std::string& tenant) {
  absl::MutexLock l(&mu_);
  const int used = static_cast<int>(episodes_.size()) + reserved_;
  if (used >= max_episodes_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("episode limit reached: ", used, " open episodes, max_episodes = ", max_episodes_));
  }
  int& mine = tenant_count_[tenant];
  if (mine >= tenant_max_episodes_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("tenant ", rpc::QuotedValue(tenant), " holds ", mine,
                     " episodes, tenant_max_episodes = ", tenant_max_episodes_));
  }
  ++mine;
  ++reserved_;
  return absl::OkStatus();
}

void EpisodeRegistry::Unreserve(const std::string& tenant) {
  absl::MutexLock l(&mu_);
  --reserved_;
  if (--tenant_count_[tenant] == 0) tenant_count_.erase(tenant);
}

void EpisodeRegistry::Forget(const EpisodeEntry& e) {
  if (--tenant_count_[e.tenant] == 0) tenant_count_.erase(e.tenant);
}

absl::flat_hash_map<std::string, int> EpisodeRegistry::TenantCounts() const {
  absl::MutexLock l(&mu_);
  return tenant_count_;
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Add(const std::string& tenant,
                                                                   std::unique_ptr<Episode> episode,
                                                                   absl::Duration idle_timeout, bool labels,
                                                                   const std::string& id) {
  auto entry = std::make_shared<EpisodeEntry>();
  entry->id = id.empty() ? rpc::NewRandomId() : id;
  entry->tenant = tenant;
  entry->idle_timeout = idle_timeout;
  entry->labels = labels;
  {
    absl::MutexLock e(&entry->mu);
    entry->episode = std::move(episode);
  }
  absl::MutexLock l(&mu_);
  if (episodes_.contains(entry->id)) {
    return absl::AlreadyExistsError(
        absl::StrCat("episode_id = ", rpc::QuotedValue(entry->id),
                     " is already open (a retry of its CreateEpisode must repeat the "
                     "same request before the episode's first Act)"));
  }
  entry->created = entry->last_used = clock_();
  --reserved_;
  episodes_[entry->id] = entry;
  return entry;
}

absl::Status EpisodeRegistry::NotFound(const std::string& id, const std::string& tenant) const {
  const std::string shown = rpc::QuotedValue(id);
  // another tenant's expired id is as unknown as one never created
  if (auto it = expired_.find(id); it != expired_.end() && it->second == tenant) {
    return absl::NotFoundError(absl::StrCat("episode_id ", shown, " expired (idle timeout)"));
  }
  return absl::NotFoundError(absl::StrCat("episode_id ", shown, " is not open"));
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Acquire(const std::string& id,
                                                                       const std::string& tenant) {
  absl::MutexLock l(&mu_);
  auto it = episodes_.find(id);
  if (it == episodes_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  it->second->busy++;
  it->second->last_used = clock_();
  return it->second;
}

void EpisodeRegistry::Release(EpisodeEntry& entry) {
  absl::MutexLock l(&mu_);
  entry.busy--;
  entry.last_used = clock_();
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Remove(const std::string& id,
                                                                      const std::string& tenant) {
  absl::MutexLock l(&mu_);
  auto it = episodes_.find(id);
  if (it == episodes_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  std::shared_ptr<EpisodeEntry> e = std::move(it->second);
  episodes_.erase(it);
  Forget(*e);
  return e;
}

std::vector<std::string> EpisodeRegistry::ExpireIdle() {
  std::vector<std::string> out;
  std::vector<std::shared_ptr<EpisodeEntry>> dropped;  // destroyed outside the lock
  absl::MutexLock l(&mu_);
  const absl::Time now = clock_();
  for (auto it = episodes_.begin(); it != episodes_.end();) {
    EpisodeEntry& e = *it->second;
    if (e.busy == 0 && now - e.last_used > e.idle_timeout) {
      out.push_back(e.id);
      Forget(e);
      expired_[e.id] = e.tenant;
      expired_order_.push_back(e.id);
      if (expired_order_.size() > kRememberExpired) {
        expired_.erase(expired_order_.front());
        expired_order_.pop_front();
      }
      dropped.push_back(std::move(it->second));
      episodes_.erase(it++);
    } else {
      ++it;
    }
  }
  return out;
}

int EpisodeRegistry::size() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(episodes_.size());
}

}  // namespace embert::sim_worker
