#include "embert/client/eval_select.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace embert::client {

std::string TaskRefString(const v1::TaskRef& ref) {
  if (!ref.has_generated()) return ref.alfred();
  return absl::StrCat("generated/", ref.generated().split(), "/", ref.generated().seed());
}

std::vector<EvalItem> SelectItems(const EvalSelection& selection, const EvalShard& shard,
                                  const v1::ListTasksResponse& listed, int* selected_tasks) {
  std::vector<EvalItem> items;
  *selected_tasks = 0;
  const int stride = std::max(1, selection.stride);
  for (int i = selection.offset; i < listed.tasks_size(); i += stride) {
    if (selection.limit > 0 && *selected_tasks >= selection.limit) break;
    const int index = (*selected_tasks)++;
    if (index % shard.count != shard.index) continue;
    const v1::TaskInfo& t = listed.tasks(i);
    const int annotations =
        selection.first_annotation ? 1 : std::max(1, static_cast<int>(t.num_annotations()));
    for (int a = 0; a < annotations; ++a) items.push_back({TaskRefString(t.ref()), a, index});
  }
  return items;
}

absl::Status ListTasks(v1::Simulator::Stub* sim, const RetryPolicy& retry, const std::string& split,
                       const std::string& task_type, v1::ListTasksResponse* out) {
  v1::ListTasksRequest list;
  list.set_split(split);
  list.set_task_type(task_type);
  return TimedCall("embert-sim", retry, absl::Seconds(120), [&](grpc::ClientContext* ctx) {
    out->Clear();
    return sim->ListTasks(ctx, list, out);
  });
}

}  // namespace embert::client
