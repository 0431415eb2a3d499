// The tasks a server can host: ALFRED trajectories under an ALFRED root,
// found by "<split>/<task>/<trial>" and listed per split. Split folders are
// scanned once and cached; every call is thread-safe.
#ifndef EMBERT_SIM_WORKER_SERVICE_TASK_CATALOG_H_
#define EMBERT_SIM_WORKER_SERVICE_TASK_CATALOG_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "embert/sim/alfred.h"
#include "embert/sim/replay.h"

namespace embert::sim_worker {

// One listed task.
struct TaskListing {
  std::string ref;              // "<split>/<task>/<trial>"; "" for generated tasks
  std::string generated_split;  // generated tasks: split and seed
  uint64_t generated_seed = 0;
  std::string task_type;  // ALFRED name
  std::string scene;      // "FloorPlanN"
  int num_annotations = 0;
  int expert_steps = 0;
  std::string goal;  // annotation 0
};

class TaskCatalog {
 public:
  explicit TaskCatalog(std::string alfred_root);

  // The tasks of `split` (a folder under json_2.1.0, or sim::kDevSplit, whose
  // refs are train's), sorted by ref, filtered
  // by task type when `task_type` is not empty, from the `offset`-th on (an
  // offset at or past the end gives none), at most `limit` of them (0: all);
  // `*total` gets the count before paging. NOT_FOUND for a missing split.
  absl::StatusOr<std::vector<TaskListing>> List(const std::string& split, const std::string& task_type,
                                                uint32_t offset, uint32_t limit, int* total);

  // The episode of `ref` with the language of annotation `annotation`.
  // INVALID_ARGUMENT for a malformed ref ("task.alfred"), a "dev/..." ref or
  // an annotation out of range; NOT_FOUND for a ref that names no trajectory.
  absl::StatusOr<sim::ReplayEpisode> Load(const std::string& ref, uint32_t annotation);

  // A procedural task (DESIGN §4): the generator's task for (split, seed) of
  // `task_type` ("" = seed mod 7). INVALID_ARGUMENT naming "task.generated.*"
  // for an unknown split or type or an annotation out of range.
  absl::StatusOr<sim::ReplayEpisode> LoadGenerated(const std::string& split, uint64_t seed,
                                                   const std::string& task_type, uint32_t annotation);

  // Listings of `count` generated tasks of `split` for seeds first_seed,
  // first_seed + 1, ... (the caller keeps first_seed + count - 1 within
  // uint64, ValidateListTasks).
  absl::StatusOr<std::vector<TaskListing>> ListGenerated(const std::string& split, uint64_t first_seed,
                                                         uint32_t count);

  const std::string& root() const { return root_; }

 private:
  struct Split {
    std::unique_ptr<sim::AlfredSource> source;
    std::map<std::string, int> index;   // "<task>/<trial>" -> source index
    std::vector<TaskListing> listings;  // filled on the first List()
  };
  absl::StatusOr<Split*> GetSplit(const std::string& split);

  const std::string root_;
  absl::Mutex mu_;
  std::map<std::string, std::unique_ptr<Split>> splits_ ABSL_GUARDED_BY(mu_);
};

// A folder name a request may use: 1 to 255 bytes of printable ASCII, no '/'
// or '\\', not "." or "..".
bool IsFolderName(const std::string& name);

// Validates a ref "<split>/<task>/<trial>": three folder names (IsFolderName).
// INVALID_ARGUMENT naming `field`.
absl::Status ValidateTaskRef(const std::string& ref, const std::string& field);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_TASK_CATALOG_H_
