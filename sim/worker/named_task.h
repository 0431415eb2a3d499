// The episode a task name names (embert/rpc/task_name.h), for the offline
// subcommands: `render --task`, `replay --task`.
#ifndef EMBERT_SIM_WORKER_NAMED_TASK_H_
#define EMBERT_SIM_WORKER_NAMED_TASK_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "embert/rpc/task_name.h"
#include "embert/sim/replay.h"

namespace embert::sim_worker {

// An ALFRED trajectory with its layout, or a procedural task, as an episode
// named `task.ref`. An ALFRED task's layouts come from `alfred_root`, or, when
// that is "" and a path named the task, from the folder holding its
// json_2.1.0; a ref with "" uses sim::DefaultAlfredRoot(). Errors name the task.
absl::StatusOr<sim::ReplayEpisode> LoadNamedTask(const rpc::TaskName& task, const std::string& alfred_root);

// The named tasks in order, each loaded by LoadNamedTask; split() is the
// first task's split.
class NamedTaskSource : public sim::TrajectorySource {
 public:
  NamedTaskSource(std::vector<rpc::TaskName> tasks, std::string alfred_root)
      : tasks_(std::move(tasks)), alfred_root_(std::move(alfred_root)) {}
  std::string split() const override { return tasks_.empty() ? "" : tasks_[0].split; }
  int size() const override { return static_cast<int>(tasks_.size()); }
  absl::StatusOr<sim::ReplayEpisode> Load(int i) const override {
    return LoadNamedTask(tasks_[static_cast<size_t>(i)], alfred_root_);
  }

 private:
  std::vector<rpc::TaskName> tasks_;
  std::string alfred_root_;
};

// Parses every `names` entry with rpc::ParseTaskName (field "--task").
absl::StatusOr<std::vector<rpc::TaskName>> ParseTaskNames(const std::vector<std::string>& names);

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_NAMED_TASK_H_
