// Room kinds, splits and layout ids of procedural scenes (DESIGN §4).
// A layout is (room kind, layout index): the footprint and the furniture.
// Splits train and valid_seen draw from the train layouts, valid_unseen from
// the held-out layouts; the two index ranges are disjoint.
#ifndef EMBERT_SIM_PROCGEN_ROOM_H_
#define EMBERT_SIM_PROCGEN_ROOM_H_

#include <array>
#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace embert::sim::procgen {

// ALFRED's four scene kinds.
enum class RoomKind : uint8_t { kKitchen, kLivingRoom, kBedroom, kBathroom };
inline constexpr int kNumRoomKinds = 4;

// One value per room kind, in RoomKind order: the generators' per-kind tables.
template <typename T>
using PerRoomKind = std::array<T, kNumRoomKinds>;

// table's entry for `kind` (the kitchen's for a value outside the enum).
template <typename T>
const T& ForRoomKind(const PerRoomKind<T>& table, RoomKind kind) {
  const int i = static_cast<int>(kind);
  return table[static_cast<size_t>(i >= 0 && i < kNumRoomKinds ? i : 0)];
}

// "kitchen", "living_room", "bedroom", "bathroom".
const char* RoomKindName(RoomKind k);
absl::StatusOr<RoomKind> RoomKindFromName(absl::string_view name);

enum class Split : uint8_t { kTrain, kValidSeen, kValidUnseen };

// "train", "valid_seen", "valid_unseen".
const char* SplitName(Split s);
// InvalidArgument naming the value and the accepted names otherwise.
absl::StatusOr<Split> SplitFromName(absl::string_view name);

// Layout indices [0, kTrainLayouts) of each kind are train layouts,
// [kTrainLayouts, kTrainLayouts + kHeldOutLayouts) are held out.
inline constexpr int kTrainLayouts = 120;
inline constexpr int kHeldOutLayouts = 30;

struct LayoutId {
  RoomKind kind = RoomKind::kKitchen;
  int index = 0;
  friend bool operator==(const LayoutId& a, const LayoutId& b) {
    return a.kind == b.kind && a.index == b.index;
  }
};

// True for held-out layouts (the valid_unseen ones).
bool IsHeldOut(const LayoutId& layout);
// True if `split` may use `layout` (train/valid_seen: train layouts only; valid_unseen: held-out only).
bool SplitAllowsLayout(Split split, const LayoutId& layout);
// "ProcKitchen_017": the floor_plan name of traj_data.json.
std::string LayoutName(const LayoutId& layout);
// Inverse of LayoutName; InvalidArgument for other strings or indices out of range.
absl::StatusOr<LayoutId> LayoutFromName(absl::string_view name);
// A unique number per layout (ALFRED's scene_num): 1000 * (kind + 1) + index.
int LayoutNumber(const LayoutId& layout);

// SplitMix64: the mixing step used to derive independent seeds.
uint64_t MixSeed(uint64_t a, uint64_t b);

}  // namespace embert::sim::procgen

#endif  // EMBERT_SIM_PROCGEN_ROOM_H_
