// Why an action failed, as the simulator says (sim/include/embert/sim/action.h
// FailureReason: the same values and numbers; the proto's enum FailureReason
// mirrors both). The policy library reads reasons, it does not depend on the
// simulator.
#ifndef EMBERT_POLICY_FAILURE_H_
#define EMBERT_POLICY_FAILURE_H_

#include <cstdint>
#include <string_view>

namespace embert::policy {

enum class FailureReason : uint8_t {
  kNone = 0,  // success, or not known
  kBlocked,
  kHorizonLimit,
  kNoTarget,
  kUnknownObject,
  kNoObjectUnderMask,
  kNotVisible,
  kNotPickupable,
  kHandFull,
  kHandEmpty,
  kNotReceptacle,
  kReceptacleClosed,
  kReceptacleFull,
  kClassNotAllowed,
  kNotOpenable,
  kAlreadyOpen,
  kAlreadyClosed,
  kNotToggleable,
  kAlreadyOn,
  kAlreadyOff,
  kNotSliceable,
  kNoKnife,
  kEpisodeOver,
};
inline constexpr int kNumFailureReasons = 23;

// The reason with wire number `value`; kNone, with *known set to false, for a
// number this library does not know (a newer simulator's).
FailureReason FailureReasonFromNumber(int value, bool* known);

// The simulator's snake_case name ("hand_full"; "none" for kNone).
std::string_view FailureReasonName(FailureReason r);

// Whether another object could succeed where `r` failed: false for the
// failures about the agent itself (an empty or full hand, no knife, the
// camera's horizon, a blocked move, the episode's end), true for the rest and
// for kNone (not known).
bool FailureDependsOnObject(FailureReason r);

}  // namespace embert::policy

#endif  // EMBERT_POLICY_FAILURE_H_
