#include "service/episode_registry.h"

#include <utility>

namespace embert::sim_worker {
namespace {

rpc::IdleRegistryNames EpisodeNames() {
  return {"episode", "episodes",
          "a retry of its CreateEpisode must repeat the same request before the episode's first Act"};
}

rpc::IdleRegistryLimits EpisodeCapacity(int max_episodes, int tenant_max_episodes) {
  rpc::IdleRegistryLimits l;
  l.max_entries = max_episodes;
  l.tenant_max_entries = tenant_max_episodes;
  return l;
}

}  // namespace

EpisodeRegistry::EpisodeRegistry(int max_episodes, int tenant_max_episodes, Clock clock)
    : episodes_(EpisodeNames(), EpisodeCapacity(max_episodes, tenant_max_episodes), std::move(clock)) {}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> EpisodeRegistry::Add(const std::string& tenant,
                                                                   std::unique_ptr<Episode> episode,
                                                                   absl::Duration idle_timeout, bool labels,
                                                                   const std::string& id) {
  auto entry = std::make_shared<EpisodeEntry>();
  entry->idle_timeout = idle_timeout;
  entry->labels = labels;
  {
    absl::MutexLock e(&entry->mu);
    entry->episode = std::move(episode);
  }
  return episodes_.Add(std::move(entry), {tenant, 0}, id);
}

}  // namespace embert::sim_worker
