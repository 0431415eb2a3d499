// The 13 ALFRED actions, their targets and their results (DESIGN §4).
#ifndef EMBERT_SIM_ACTION_H_
#define EMBERT_SIM_ACTION_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "embert/sim/mask.h"
#include "embert/sim/object_handle.h"

namespace embert::sim {

enum class ActionType : uint8_t {
  kMoveAhead,
  kRotateLeft,
  kRotateRight,
  kLookUp,
  kLookDown,
  kPickupObject,
  kPutObject,
  kOpenObject,
  kCloseObject,
  kToggleObjectOn,
  kToggleObjectOff,
  kSliceObject,
  kStop,
};
inline constexpr int kNumActionTypes = 13;

// ALFRED's API name ("MoveAhead", "PickupObject", ...).
const char* ActionName(ActionType a);
// Accepts the API name or ALFRED's discrete name ("MoveAhead_25", "LookDown_15",
// "RotateLeft_90"); NotFound otherwise.
absl::StatusOr<ActionType> ActionFromName(absl::string_view name);
// True for the seven actions that need a target object.
bool IsInteraction(ActionType a);
// True for the five that only move the agent or its camera (MoveAhead,
// RotateLeft/Right, LookUp/Down).
bool IsNavigation(ActionType a);

// Why a step failed; kNone on success.
enum class FailureReason : uint8_t {
  kNone,
  kBlocked,            // MoveAhead into an obstacle or off the reachable grid
  kHorizonLimit,       // LookUp past -30° or LookDown past 60°
  kNoTarget,           // an interaction with neither object nor mask
  kUnknownObject,      // the object handle or id does not exist (or was sliced away)
  kNoObjectUnderMask,  // no eligible object overlaps the mask
  kNotVisible,         // target out of view, too far, occluded or enclosed
  kNotPickupable,
  kHandFull,   // Pickup while holding something
  kHandEmpty,  // Put with nothing in hand
  kNotReceptacle,
  kReceptacleClosed,  // Put into a closed openable
  kReceptacleFull,    // Put beyond the receptacle's capacity
  kClassNotAllowed,   // Put of a class the receptacle does not take
  kNotOpenable,
  kAlreadyOpen,
  kAlreadyClosed,
  kNotToggleable,
  kAlreadyOn,
  kAlreadyOff,
  kNotSliceable,
  kNoKnife,      // Slice without Knife/ButterKnife in hand
  kEpisodeOver,  // a step after Stop or a limit
};
// A short snake_case name ("hand_full").
const char* FailureName(FailureReason r);

// One step. Interactions name their target by handle (expert, oracle) or by a
// mask over the front view with the instance map the renderer produced for it
// (the pointers are borrowed for the call only). A handle wins over a mask.
// PutObject's target is the receptacle; the held object is implied.
struct Action {
  ActionType type = ActionType::kStop;
  ObjectHandle object = kNoObject;
  const InstanceMap* instances = nullptr;
  const PixelMask* mask = nullptr;
};

struct ActionResult {
  bool success = false;
  FailureReason reason = FailureReason::kNone;
  ObjectHandle target = kNoObject;  // the resolved target of an interaction
  std::string message;              // human-readable reason on failure
};

}  // namespace embert::sim

#endif  // EMBERT_SIM_ACTION_H_
