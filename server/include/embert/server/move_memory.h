// What a session has learned about the floor from its own moves.
//
// embertd cannot see the simulator's grid, but it sees every action the
// session returned and, in the next request, whether it succeeded. ALFRED's
// agent moves on a grid: a MoveAhead that succeeds goes exactly one cell along
// the heading it was taken at, and a refused one leaves the agent where it
// was. Dead reckoning on that grid gives the agent's cell relative to where
// the session started; the cells a MoveAhead was refused into are remembered,
// so that the session does not walk into the same obstacle again. The
// simulator refuses a move by its target cell alone (a cell that is not
// navigable), so a cell known to be blocked is blocked from every side.
#ifndef EMBERT_SERVER_MOVE_MEMORY_H_
#define EMBERT_SERVER_MOVE_MEMORY_H_

#include <cstddef>
#include <cstdint>

#include "absl/container/flat_hash_set.h"

namespace embert::server {

class MoveMemory {
 public:
  // The heading index (0..3) of a yaw in degrees: the nearest multiple of 90,
  // clockwise from the session's own frame; any float, negative included.
  static int HeadingOf(float yaw_deg);

  // The outcome of a MoveAhead taken facing `yaw_deg`. Other actions do not
  // move the agent and need no record: headings are read from each step's
  // panorama (agent_yaw_deg), not integrated.
  void RecordMoveAhead(float yaw_deg, bool succeeded);

  // Whether a MoveAhead facing `yaw_deg` from the current cell goes into a
  // cell where one was refused before.
  bool IsKnownBlocked(float yaw_deg) const;

  // The position is no longer known (a step whose outcome was not reported):
  // starts over at a new origin with nothing known.
  void Forget();

  int blocked_cells() const { return static_cast<int>(blocked_.size()); }
  size_t bytes() const;

 private:
  struct Cell {
    int32_t x = 0, z = 0;
    bool operator==(const Cell&) const = default;
    template <typename H>
    friend H AbslHashValue(H h, const Cell& c) {
      return H::combine(std::move(h), c.x, c.z);
    }
  };
  Cell Ahead(float yaw_deg) const;

  Cell at_;                            // relative to the session's first cell
  absl::flat_hash_set<Cell> blocked_;  // cells a MoveAhead was refused into
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_MOVE_MEMORY_H_
