// Durable episodes: embert-sim's state_dir (docs/operations.md, Durable
// episodes). An episode is deterministic, so its log, <state_dir>/episodes/
// <id>.log, holds how it began (the CreateEpisodeRequest, its tenant) and each
// applied action (the ActRequest, mask included), as checksummed records
// (rpc/record_log.h). At start-up each episode is rebuilt by replaying its
// actions through the same code as Act; a torn tail loses the actions in it.
#ifndef EMBERT_SIM_WORKER_SERVICE_EPISODE_JOURNAL_H_
#define EMBERT_SIM_WORKER_SERVICE_EPISODE_JOURNAL_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "embert/state/v1/episode_record.pb.h"

namespace embert::sim_worker {

inline constexpr uint32_t kEpisodeRecordFormat = 1;

class EpisodeJournal {
 public:
  // Creates <state_dir>/episodes. `sync`: every record is fdatasync'ed before
  // the call that wrote it is answered (else written, so that a crash of the
  // process loses nothing, and synced by the kernel in its time).
  static absl::StatusOr<std::unique_ptr<EpisodeJournal>> Open(const std::string& state_dir, bool sync);

  // The first record of an episode's log.
  absl::Status Start(const state::v1::EpisodeStart& start);
  // An action applied to an open episode (one removed meanwhile is not written again).
  absl::Status Act(const std::string& id, const v1::ActRequest& act);
  // Removes the episode's log (closed, expired, or not restorable).
  void Remove(const std::string& id);

  struct Stored {
    state::v1::EpisodeStart start;
    std::vector<v1::ActRequest> acts;
  };
  // Every log: its episode, and a line for each log cut back (a bad tail) or removed.
  struct Loaded {
    std::vector<Stored> episodes;
    std::vector<std::string> repaired, dropped;
  };
  Loaded Load();

  int64_t bytes() const;

 private:
  EpisodeJournal(std::string dir, bool sync) : dir_(std::move(dir)), sync_(sync) {}
  std::string PathOf(const std::string& id) const;

  const std::string dir_;
  const bool sync_;
  mutable absl::Mutex mu_;  // held around each write, so a removed log stays removed
  absl::flat_hash_set<std::string> open_ ABSL_GUARDED_BY(mu_);
  int64_t bytes_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_EPISODE_JOURNAL_H_
