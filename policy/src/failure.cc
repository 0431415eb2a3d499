#include "embert/policy/failure.h"

#include <array>

namespace embert::policy {
namespace {

constexpr std::array<std::string_view, kNumFailureReasons> kNames = {"none",
                                                                     "blocked",
                                                                     "horizon_limit",
                                                                     "no_target",
                                                                     "unknown_object",
                                                                     "no_object_under_mask",
                                                                     "not_visible",
                                                                     "not_pickupable",
                                                                     "hand_full",
                                                                     "hand_empty",
                                                                     "not_receptacle",
                                                                     "receptacle_closed",
                                                                     "receptacle_full",
                                                                     "class_not_allowed",
                                                                     "not_openable",
                                                                     "already_open",
                                                                     "already_closed",
                                                                     "not_toggleable",
                                                                     "already_on",
                                                                     "already_off",
                                                                     "not_sliceable",
                                                                     "no_knife",
                                                                     "episode_over"};

}  // namespace

FailureReason FailureReasonFromNumber(int value, bool* known) {
  *known = value >= 0 && value < kNumFailureReasons;
  return *known ? static_cast<FailureReason>(value) : FailureReason::kNone;
}

std::string_view FailureReasonName(FailureReason r) {
  const auto i = static_cast<size_t>(r);
  return i < kNames.size() ? kNames[i] : "unknown";
}

bool FailureDependsOnObject(FailureReason r) {
  switch (r) {
    case FailureReason::kHandEmpty:
    case FailureReason::kHandFull:
    case FailureReason::kNoKnife:
    case FailureReason::kBlocked:
    case FailureReason::kHorizonLimit:
    case FailureReason::kEpisodeOver:
      return false;
    default:
      return true;
  }
}

}  // namespace embert::policy
