// SceneSpec validation.
#include "embert/sim/scene_spec.h"

#include <cmath>
#include <string>
#include <unordered_map>

#include "absl/strings/str_cat.h"

namespace embert::sim {

absl::Status SceneSpec::Validate() const {
  std::unordered_map<std::string, size_t> index;
  for (size_t i = 0; i < objects.size(); ++i) {
    const ObjectSpec& o = objects[i];
    const std::string where = absl::StrCat("objects[", i, "]");
    if (o.id.empty()) return absl::InvalidArgumentError(absl::StrCat(where, ".id is empty"));
    if (o.cls == ObjectClass::kNone || static_cast<int>(o.cls) >= kNumObjectClasses) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".cls of \"", o.id, "\" is not a class"));
    }
    if (!index.emplace(o.id, i).second) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".id \"", o.id, "\" is a duplicate"));
    }
    if (o.extents.x < 0 || o.extents.y < 0 || o.extents.z < 0) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".extents of \"", o.id, "\" must be >= 0"));
    }
    if (o.open && !HasFlags(o.cls, kOpenable)) {
      return absl::InvalidArgumentError(absl::StrCat(where, ".open: ", ClassName(o.cls), " is not openable"));
    }
    if (o.toggled && !HasFlags(o.cls, kToggleable)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ".toggled: ", ClassName(o.cls), " is not toggleable"));
    }
  }
  for (size_t i = 0; i < objects.size(); ++i) {
    const ObjectSpec& o = objects[i];
    if (o.parent_id.empty()) continue;
    auto it = index.find(o.parent_id);
    if (it == index.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("objects[", i, "].parent_id \"", o.parent_id, "\" names no object"));
    }
    if (!HasFlags(objects[it->second].cls, kReceptacle)) {
      return absl::InvalidArgumentError(
          absl::StrCat("objects[", i, "].parent_id \"", o.parent_id, "\" is not a receptacle"));
    }
    // walk up: a cycle would revisit i within objects.size() steps
    size_t j = it->second;
    for (size_t steps = 0; steps <= objects.size(); ++steps) {
      if (j == i) {
        return absl::InvalidArgumentError(
            absl::StrCat("objects[", i, "].parent_id \"", o.parent_id, "\" makes a cycle"));
      }
      if (objects[j].parent_id.empty()) break;
      auto up = index.find(objects[j].parent_id);
      if (up == index.end()) break;
      j = up->second;
    }
  }
  if (reachable.empty()) return absl::InvalidArgumentError("reachable is empty");
  bool start_ok = false;
  for (const GridCell& c : reachable) start_ok |= c == agent.cell;
  if (!start_ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("agent.cell (", agent.cell.gx, ", ", agent.cell.gz, ") is not a reachable cell"));
  }
  if (agent.yaw % 90 != 0 || agent.yaw < 0 || agent.yaw >= 360) {
    return absl::InvalidArgumentError(absl::StrCat("agent.yaw ", agent.yaw, " must be 0, 90, 180 or 270"));
  }
  if (agent.horizon % kHorizonStep != 0 || agent.horizon < kHorizonMin || agent.horizon > kHorizonMax) {
    return absl::InvalidArgumentError(
        absl::StrCat("agent.horizon ", agent.horizon, " must be a multiple of 15 in [-30, 60]"));
  }
  if (!(std::abs(camera_height) < 10.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("camera_height ", camera_height, " must be within 10 m of the origin"));
  }
  return absl::OkStatus();
}

}  // namespace embert::sim
