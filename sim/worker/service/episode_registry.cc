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

EpisodeRegistry::EpisodeRegistry(int max_episodes, Clock clock)
    : max_episodes_(max_episodes), clock_(std::move(clock)) {}

absl::Status EpisodeRegistry::Reserve() {
  absl::MutexLock l(&mu_);
  const int used = static_cast<int>(episodes_.size()) + reserved_;
  if (used >= max_episodes_) {
    return absl::ResourceExhaustedError(absl::StrCat("episode limit reached: ", used,
                                                     " open episodes, max_episodes = ",
                                                     max_episodes_));
  }
  ++reserved_;
  return absl::OkStatus();
}

void EpisodeRegistry::Unreserve() {
  absl::MutexLock l(&mu_);
  --reserved_;
}

std::shared_ptr<EpisodeEntry> EpisodeRegistry::Add(std::unique_ptr<Episode> episode,
                                                   absl::Duration idle_timeout, bool labels) {
  auto entry = std::make_shared<EpisodeEntry>();
  entry->id = rpc::NewRandomId();
  entry->idle_timeout = idle_timeout;
  entry->labels = labels;
  {
    absl::MutexLock e(&entry->mu);
    entry->episode = std::move(episode);
  }
  absl::MutexLock l(&mu_);
  entry->created = entry->last_used = clock_();
  --reserved_;
  episodes_[entry->id] = entry;
  return entry;
}

absl::Status EpisodeRegistry::NotFound(const std::string& id) const {
  const std::string shown = rpc::QuotedValue(id);
  if (expired_.contains(id)) {
    return absl::NotFoundError(absl::StrCat("episode_id ", shown, " expired (idle timeout)"));
  }
  return absl::NotFoundError(absl::StrCat("episode_id ", shown, " is not open"));
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Acquire(const std::string& id) {
  absl::MutexLock l(&mu_);
  auto it = episodes_.find(id);
  if (it == episodes_.end()) return NotFound(id);
  it->second->busy++;
  it->second->last_used = clock_();
  return it->second;
}

void EpisodeRegistry::Release(EpisodeEntry& entry) {
  absl::MutexLock l(&mu_);
  entry.busy--;
  entry.last_used = clock_();
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Remove(const std::string& id) {
  absl::MutexLock l(&mu_);
  auto it = episodes_.find(id);
  if (it == episodes_.end()) return NotFound(id);
  std::shared_ptr<EpisodeEntry> e = std::move(it->second);
  episodes_.erase(it);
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
      expired_.insert(e.id);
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
