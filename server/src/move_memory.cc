#include "embert/server/move_memory.h"

#include <cmath>

namespace embert::server {

int MoveMemory::HeadingOf(float yaw_deg) {
  if (!std::isfinite(yaw_deg)) return 0;
  const double quarter = std::nearbyint(std::fmod(static_cast<double>(yaw_deg), 360.0) / 90.0);
  return (static_cast<int>(quarter) % 4 + 4) % 4;
}

MoveMemory::Cell MoveMemory::Ahead(float yaw_deg) const {
  // heading 0 is +z, 90 degrees clockwise is +x (the simulator's convention;
  // any fixed one would do, the frame is the session's own)
  static constexpr int32_t kDx[4] = {0, 1, 0, -1};
  static constexpr int32_t kDz[4] = {1, 0, -1, 0};
  const int k = HeadingOf(yaw_deg);
  return Cell{at_.x + kDx[k], at_.z + kDz[k]};
}

void MoveMemory::RecordMoveAhead(float yaw_deg, bool succeeded) {
  const Cell next = Ahead(yaw_deg);
  if (succeeded) {
    at_ = next;
  } else {
    blocked_.insert(next);
  }
}

bool MoveMemory::IsKnownBlocked(float yaw_deg) const { return blocked_.contains(Ahead(yaw_deg)); }

void MoveMemory::Forget() {
  at_ = Cell{};
  blocked_.clear();
}

size_t MoveMemory::bytes() const { return sizeof(*this) + blocked_.capacity() * (sizeof(Cell) + 1); }

}  // namespace embert::server
