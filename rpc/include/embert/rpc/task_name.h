// How every command names a task (`embert run --task`, `embert-sim render
// --task`, `embert-sim replay --task`, ...), parsed in one place:
//
//   valid_seen/<task folder>/<trial folder>    an ALFRED trajectory, under an ALFRED root
//   generated/<split>/<seed>[/<task_type>]     a procedural task (docs/procgen.md)
//   PATH                                       a trial folder or its traj_data.json
//
// A path is recognised by existing on disk (or by ending in traj_data.json,
// or by starting with '/' or '.'); it names the same ALFRED trajectory as its
// last three folders, so "data/alfred/json_2.1.0/valid_seen/T/R" and
// "valid_seen/T/R" are one task.
#ifndef EMBERT_RPC_TASK_NAME_H_
#define EMBERT_RPC_TASK_NAME_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace embert::rpc {

struct TaskName {
  bool generated = false;
  // ALFRED: "<split>/<task>/<trial>"; generated: "generated/<split>/<seed>[/<task_type>]"
  std::string ref;
  std::string split;      // ALFRED's split folder, or the generator's split
  std::string trial_dir;  // ALFRED named by a path: that trial folder; else ""
  uint64_t seed = 0;      // generated only
  std::string task_type;  // generated only; "" = any

  // traj_data.json of an ALFRED task: in trial_dir when a path named it,
  // else under `alfred_root`/json_2.1.0/.
  std::string TrajDataPath(const std::string& alfred_root) const;
};

// Parses `name` (the forms above). INVALID_ARGUMENT names `field`, the value
// and the forms; NOT_FOUND when a path holds no traj_data.json.
absl::StatusOr<TaskName> ParseTaskName(absl::string_view field, absl::string_view name);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_TASK_NAME_H_
