// Navigation for the procedural expert: which poses see an object (the
// World's own visibility rule, World::SightFrom, asked at hypothetical poses)
// and A* over (cell, yaw) on the reachable grid to the cheapest such pose,
// followed by the LookUp/LookDown steps to its horizon.
#ifndef EMBERT_SIM_PROCGEN_NAVIGATION_H_
#define EMBERT_SIM_PROCGEN_NAVIGATION_H_

#include <vector>

#include "absl/status/statusor.h"
#include "embert/sim/action.h"
#include "embert/sim/object_handle.h"
#include "embert/sim/scene_spec.h"

namespace embert::sim {
class World;
}  // namespace embert::sim

namespace embert::sim::procgen {

class Navigator {
 public:
  // Mirrors the free cells of `world` (its reachable cells, which must be
  // the ones it was built from). `world` is borrowed and must outlive this.
  Navigator(const World& world, const std::vector<GridCell>& reachable);
  ~Navigator();
  Navigator(const Navigator&) = delete;
  Navigator& operator=(const Navigator&) = delete;

  // True if object h would be visible with the agent at `pose`, in the
  // world's current state. ignore_enclosure: as if its closed receptacle were open.
  bool VisibleFrom(const AgentPose& pose, ObjectHandle h, bool ignore_enclosure) const;

  // The cheapest action sequence (MoveAhead, RotateLeft/Right, then
  // LookUp/LookDown) from `from` to a pose that sees every target, skipping
  // the poses in `exclude`. NotFound if no reachable pose sees them all.
  absl::StatusOr<std::vector<ActionType>> PathToView(const AgentPose& from,
                                                     const std::vector<ObjectHandle>& targets,
                                                     bool ignore_enclosure,
                                                     const std::vector<AgentPose>& exclude) const;

  // The cheapest action sequence from `from` to exactly `to` (cell, yaw, then
  // the LookUp/LookDown steps to its horizon); empty when already there.
  // NotFound if either cell is not free or no path joins them.
  absl::StatusOr<std::vector<ActionType>> PathToPose(const AgentPose& from, const AgentPose& to) const;

  // The pose reached by applying `actions` from `from` (moves assumed to succeed).
  static AgentPose Apply(const AgentPose& from, const std::vector<ActionType>& actions);

 private:
  // A* over (cell, yaw) from `from` to the cheapest state s with goal[s] >= 0
  // (goal[s]: the extra cost of ending there); *last = that state.
  absl::StatusOr<std::vector<ActionType>> Search(const AgentPose& from, const std::vector<int>& goal,
                                                 const std::vector<GridCell>& goal_cells, int* last) const;
  int CellIndex(GridCell c) const;  // into free_, for a cell of the bounding box
  bool IsFreeCell(GridCell c) const;
  bool SeesFromCell(GridCell cell, ObjectHandle h, bool ignore_enclosure) const;
  bool InFrustum(const AgentPose& pose, ObjectHandle h) const;

  const World& world_;
  int x0_ = 0, z0_ = 0, w_ = 0, d_ = 0;  // grid bounding box of the free cells
  std::vector<char> free_;               // [d_ * w_], World::IsFree per cell
};

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_NAVIGATION_H_
