#include "embert/server/outcome_memory.h"

#include <algorithm>
#include <cmath>

namespace embert::server {

int OutcomeMemory::HeadingOf(float yaw_deg) {
  if (!std::isfinite(yaw_deg)) return 0;
  const double quarter = std::nearbyint(std::fmod(static_cast<double>(yaw_deg), 360.0) / 90.0);
  return (static_cast<int>(quarter) % 4 + 4) % 4;
}

OutcomeMemory::Cell OutcomeMemory::Ahead(float yaw_deg) const {
  // heading 0 is +z, 90 degrees clockwise is +x (the simulator's convention;
  // any fixed one would do, the frame is the session's own)
  static constexpr int32_t kDx[4] = {0, 1, 0, -1};
  static constexpr int32_t kDz[4] = {1, 0, -1, 0};
  const int k = HeadingOf(yaw_deg);
  return Cell{at_.x + kDx[k], at_.z + kDz[k]};
}

void OutcomeMemory::Record(std::string_view action, float yaw_deg, float horizon_deg, bool succeeded,
                           std::string_view failure_reason) {
  if (action == "MoveAhead") {
    const Cell next = Ahead(yaw_deg);
    if (succeeded) {
      at_ = next;
    } else if (failure_reason.empty() || failure_reason == "blocked") {
      blocked_.insert(next);
    }
  } else if (action == "PickupObject" && (succeeded || failure_reason == "hand_full")) {
    holding_ = true;
  } else if (action == "PutObject" && (succeeded || failure_reason == "hand_empty")) {
    holding_ = false;
  } else if (!succeeded && failure_reason == "horizon_limit" && std::isfinite(horizon_deg)) {
    // positive horizons look down
    if (action == "LookDown")
      down_refused_at_ = std::min(down_refused_at_.value_or(horizon_deg), horizon_deg);
    if (action == "LookUp") up_refused_at_ = std::max(up_refused_at_.value_or(horizon_deg), horizon_deg);
  }
}

std::string_view OutcomeMemory::KnownFailure(std::string_view action, float yaw_deg,
                                             float horizon_deg) const {
  if (action == "MoveAhead" && blocked_.contains(Ahead(yaw_deg))) return "blocked";
  if (action == "PutObject" && holding_ == false) return "hand_empty";
  if (action == "PickupObject" && holding_ == true) return "hand_full";
  if (action == "LookDown" && down_refused_at_ && horizon_deg >= *down_refused_at_) return "horizon_limit";
  if (action == "LookUp" && up_refused_at_ && horizon_deg <= *up_refused_at_) return "horizon_limit";
  return "";
}

void OutcomeMemory::Forget() {
  at_ = Cell{};
  blocked_.clear();
  holding_.reset();
  // the camera's limits do not depend on where the agent is
}

size_t OutcomeMemory::bytes() const { return sizeof(*this) + blocked_.capacity() * (sizeof(Cell) + 1); }

}  // namespace embert::server
