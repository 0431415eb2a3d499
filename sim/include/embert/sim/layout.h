// Layout: the static geometry of a scene on Box2D (DESIGN §4). Blocked grid
// cells (everything the agent may not stand on) are static boxes; the agent
// is a circle tested for overlap. Furniture footprints are a second category
// of static boxes carrying a 3-D height range, used for line of sight.
#ifndef EMBERT_SIM_LAYOUT_H_
#define EMBERT_SIM_LAYOUT_H_

#include <array>
#include <memory>
#include <vector>

#include "absl/functional/function_ref.h"
#include "embert/sim/object_handle.h"
#include "embert/sim/scene_spec.h"

class b2World;

namespace embert::sim {

// An axis-aligned 3-D box.
struct Box3 {
  Vec3 lo;
  Vec3 hi;
  static Box3 FromCenter(const Vec3& center, const Vec3& extents);
  bool Contains(const Vec3& p) const;
  Vec3 Clamp(const Vec3& p) const;  // the point of the box nearest p
};

// Length of the part of segment a->b inside `box` (0 if it misses).
double SegmentInsideLength(const Vec3& a, const Vec3& b, const Box3& box);

// Calls run(gx0, gx1, gz) for every maximal run of cells gx0..gx1 along x, in
// [x0, x1] x [z0, z1], row by row, whose cells all satisfy in_run(gx, gz);
// each cell is tested once. Blocked cells become one box per run this way.
template <typename InRun, typename Run>
void ForEachRunAlongX(int x0, int z0, int x1, int z1, InRun in_run, Run run) {
  for (int gz = z0; gz <= z1; ++gz) {
    int begin = x0;
    bool open = false;
    for (int gx = x0; gx <= x1; ++gx) {
      const bool in = in_run(gx, gz);
      if (in && !open) begin = gx;
      if (!in && open) run(begin, gx - 1, gz);
      open = in;
    }
    if (open) run(begin, x1, gz);
  }
}

class Layout {
 public:
  inline static constexpr double kAgentRadius = 0.1;

  // Blocks every cell of the reachable cells' bounding box (plus a 2-cell
  // margin) that is not listed in `reachable`.
  explicit Layout(const std::vector<GridCell>& reachable);
  ~Layout();
  Layout(const Layout&) = delete;
  Layout& operator=(const Layout&) = delete;

  // Adds the footprint of a piece of furniture (an occluder for line of sight).
  void AddOccluder(ObjectHandle h, const Box3& box);

  // True if a circle of kAgentRadius centred on `cell` touches no blocked cell
  // (cells outside the grid's bounding box plus margin are never free).
  bool IsFree(GridCell cell) const;

  // The first-found occluder whose 3-D box segment a->b crosses for more than
  // `tolerance` metres, skipping those with skip(h); kNoObject if none. Box2D
  // finds the candidate footprints by a raycast; the height test is exact.
  ObjectHandle SegmentBlocked(const Vec3& a, const Vec3& b, double tolerance,
                              absl::FunctionRef<bool(ObjectHandle)> skip) const;

  int num_blocked_fixtures() const { return num_blocked_; }

 private:
  std::unique_ptr<b2World> world_;
  std::vector<Box3> occluder_boxes_;  // indexed by fixture user data - 1
  std::vector<ObjectHandle> occluder_handles_;
  int num_blocked_ = 0;
  std::array<int, 4> bounds_ = {0, 0, -1, -1};  // gx0, gz0, gx1, gz1 of the blocked margin
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_LAYOUT_H_
