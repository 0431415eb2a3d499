// Which episodes `embert eval` runs: every stride-th listed task from
// offset, at most limit of them, then one shard's share of them, each with
// all its annotations (ALFRED's protocol) or the first only.
//
//   std::vector<EvalItem> items = SelectItems(selection, shard, listed, &selected_tasks);
#ifndef EMBERT_CLIENT_EVAL_SELECT_H_
#define EMBERT_CLIENT_EVAL_SELECT_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "embert/client/channel.h"
#include "embert/client/eval_report.h"
#include "embert/v1/sim.grpc.pb.h"

namespace embert::client {

// What --offset, --stride, --limit and --annotations say.
struct EvalSelection {
  int offset = 0;
  int stride = 1;                 // >= 1
  int limit = 0;                  // 0: all
  bool first_annotation = false;  // --annotations first
};

// One episode of the evaluation: a task and one of its annotations.
struct EvalItem {
  std::string task;  // the --task form of the listed ref (TaskRefString)
  int annotation = 0;
  int task_index = 0;  // the task's place in the whole selection, every shard's
};

// The --task form of a listed ref: the ALFRED path, or generated/<split>/<seed>.
std::string TaskRefString(const v1::TaskRef& ref);

// The items of `shard` in selection order; *selected_tasks: the tasks of the
// whole selection. A task listing no annotations runs annotation 0.
std::vector<EvalItem> SelectItems(const EvalSelection& selection, const EvalShard& shard,
                                  const v1::ListTasksResponse& listed, int* selected_tasks);

// ListTasks of `split` (only `task_type`'s when not empty) on embert-sim: a
// read, retried as `retry` says (embert-sim restarting); its error NamedStatus.
absl::Status ListTasks(v1::Simulator::Stub* sim, const RetryPolicy& retry, const std::string& split,
                       const std::string& task_type, v1::ListTasksResponse* out);

}  // namespace embert::client

#endif  // EMBERT_CLIENT_EVAL_SELECT_H_
