// Room kinds, splits and layout ids.
#include "embert/sim/procgen/room.h"

#include <cstdio>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace embert::sim::procgen {
namespace {

constexpr const char* kKindNames[kNumRoomKinds] = {"kitchen", "living_room", "bedroom", "bathroom"};
constexpr const char* kKindPrefix[kNumRoomKinds] = {"ProcKitchen_", "ProcLivingRoom_", "ProcBedroom_",
                                                    "ProcBathroom_"};
constexpr const char* kSplitNames[3] = {"train", "valid_seen", "valid_unseen"};

}  // namespace

const char* RoomKindName(RoomKind k) {
  const int i = static_cast<int>(k);
  return (i >= 0 && i < kNumRoomKinds) ? kKindNames[i] : "";
}

absl::StatusOr<RoomKind> RoomKindFromName(absl::string_view name) {
  for (int i = 0; i < kNumRoomKinds; ++i) {
    if (name == kKindNames[i]) return static_cast<RoomKind>(i);
  }
  return absl::InvalidArgumentError(absl::StrCat("room kind \"", std::string(name.data(), name.size()),
                                                 "\" is not kitchen, living_room, bedroom or bathroom"));
}

const char* SplitName(Split s) {
  const int i = static_cast<int>(s);
  return (i >= 0 && i < 3) ? kSplitNames[i] : "";
}

absl::StatusOr<Split> SplitFromName(absl::string_view name) {
  for (int i = 0; i < 3; ++i) {
    if (name == kSplitNames[i]) return static_cast<Split>(i);
  }
  return absl::InvalidArgumentError(absl::StrCat("split \"", std::string(name.data(), name.size()),
                                                 "\" is not train, valid_seen or valid_unseen"));
}

bool IsHeldOut(const LayoutId& layout) {
  return layout.index >= kTrainLayouts && layout.index < kTrainLayouts + kHeldOutLayouts;
}

bool SplitAllowsLayout(Split split, const LayoutId& layout) {
  if (layout.index < 0 || layout.index >= kTrainLayouts + kHeldOutLayouts) return false;
  return (split == Split::kValidUnseen) == IsHeldOut(layout);
}

std::string LayoutName(const LayoutId& layout) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d", layout.index);
  return absl::StrCat(kKindPrefix[static_cast<int>(layout.kind)], buf);
}

absl::StatusOr<LayoutId> LayoutFromName(absl::string_view name) {
  for (int k = 0; k < kNumRoomKinds; ++k) {
    const absl::string_view prefix = kKindPrefix[k];
    if (name.size() <= prefix.size() || name.substr(0, prefix.size()) != prefix) continue;
    int index = -1;
    if (!absl::SimpleAtoi(name.substr(prefix.size()), &index) || index < 0 ||
        index >= kTrainLayouts + kHeldOutLayouts) {
      break;
    }
    return LayoutId{static_cast<RoomKind>(k), index};
  }
  return absl::InvalidArgumentError(absl::StrCat("floor_plan \"", std::string(name.data(), name.size()),
                                                 "\" is not a procedural layout (ProcKitchen_000 .. ",
                                                 kTrainLayouts + kHeldOutLayouts - 1, ")"));
}

int LayoutNumber(const LayoutId& layout) { return 1000 * (static_cast<int>(layout.kind) + 1) + layout.index; }

uint64_t MixSeed(uint64_t a, uint64_t b) {
  uint64_t z = a + 0x9e3779b97f4a7c15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace embert::sim::procgen
