#include "embert/policy/outcome_memory.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "embert/model/byte_codec.h"

namespace embert::policy {

int OutcomeMemory::HeadingOf(float yaw_deg) {
  if (!std::isfinite(yaw_deg)) return 0;
  const double quarter = std::nearbyint(std::fmod(static_cast<double>(yaw_deg), 360.0) / 90.0);
  return (static_cast<int>(quarter) % 4 + 4) % 4;
}

OutcomeMemory::Cell OutcomeMemory::Step(Cell from, int heading) {
  // heading 0 is +z, 90 degrees clockwise is +x (the simulator's convention;
  // any fixed one would do, the frame is the session's own)
  static constexpr int32_t kDx[4] = {0, 1, 0, -1};
  static constexpr int32_t kDz[4] = {1, 0, -1, 0};
  return Cell{from.x + kDx[heading], from.z + kDz[heading]};
}

void OutcomeMemory::Record(std::string_view action, float yaw_deg, float horizon_deg, bool succeeded,
                           std::string_view failure_reason, int object_tag) {
  if (action == "PickupObject" && succeeded) {
    hand_ = Hand{object_tag};
  } else if (action == "PutObject" && succeeded) {
    puts_ = {Put{hand_.held, object_tag}, puts_[0]};
    put_at_ = State{at_, HeadingOf(yaw_deg)};
    hand_ = Hand{-1, hand_.held, object_tag, false};
  } else if (action == "CloseObject" && succeeded && object_tag >= 0 && object_tag == hand_.put_into) {
    hand_.put_into_closed = true;
  } else if (action == "OpenObject" && (succeeded || failure_reason == "already_open") && object_tag >= 0 &&
             object_tag == hand_.put_into) {
    hand_.put_into_closed = false;
  }
  if (action == "ToggleObjectOn" && (succeeded || failure_reason == "already_on")) lit_ = true;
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
    if (action == "LookDown") {
      down_refused_at_ = std::min(down_refused_at_.value_or(horizon_deg), horizon_deg);
    }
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

void OutcomeMemory::Arrive(float yaw_deg) {
  const State now{at_, HeadingOf(yaw_deg)};
  if (last_state_ == now) return;
  last_state_ = now;
  ++state_arrivals_[now];
  ++cell_arrivals_[now.cell];
}

bool OutcomeMemory::AtLastPut(float yaw_deg) const { return put_at_ == State{at_, HeadingOf(yaw_deg)}; }

int OutcomeMemory::ArrivalsHere(float yaw_deg) const {
  auto it = state_arrivals_.find(State{at_, HeadingOf(yaw_deg)});
  return it == state_arrivals_.end() ? 0 : it->second;
}

std::optional<OutcomeMemory::Wear> OutcomeMemory::WearAfter(std::string_view action, float yaw_deg) const {
  State next{at_, HeadingOf(yaw_deg)};
  if (action == "MoveAhead") {
    next.cell = Step(at_, next.heading);
    if (blocked_.contains(next.cell)) return std::nullopt;
  } else if (action == "RotateLeft") {
    next.heading = (next.heading + 3) % 4;
  } else if (action == "RotateRight") {
    next.heading = (next.heading + 1) % 4;
  } else {
    return std::nullopt;
  }
  const Cell faced = Step(next.cell, next.heading);
  const auto state = state_arrivals_.find(next);
  const auto cell = cell_arrivals_.find(faced);
  return Wear{blocked_.contains(faced), state == state_arrivals_.end() ? 0 : state->second,
              cell == cell_arrivals_.end() ? 0 : cell->second};
}

void OutcomeMemory::Forget() {
  at_ = Cell{};
  blocked_.clear();
  state_arrivals_.clear();
  cell_arrivals_.clear();
  last_state_.reset();
  put_at_.reset();
  holding_.reset();
  hand_ = Hand{};
  // the camera's limits, what was put where and what was lit do not depend on
  // where the agent is
}

size_t OutcomeMemory::bytes() const {
  // each slot of a swiss table costs its value and one control byte
  return sizeof(*this) + blocked_.capacity() * (sizeof(Cell) + 1) +
         state_arrivals_.capacity() * (sizeof(std::pair<State, int>) + 1) +
         cell_arrivals_.capacity() * (sizeof(std::pair<Cell, int>) + 1);
}

namespace {

// Cells, states and counts in a fixed order, so that equal memories give equal bytes.
template <typename Map, typename KeyLess>
auto Sorted(const Map& m, KeyLess less) {
  std::vector<std::pair<typename Map::key_type, int>> v(m.begin(), m.end());
  std::sort(v.begin(), v.end(), [&](const auto& a, const auto& b) { return less(a.first, b.first); });
  return v;
}

}  // namespace

bool OutcomeMemory::Less(const Cell& a, const Cell& b) { return a.x != b.x ? a.x < b.x : a.z < b.z; }
bool OutcomeMemory::Less(const State& a, const State& b) {
  return a.cell == b.cell ? a.heading < b.heading : Less(a.cell, b.cell);
}

std::string OutcomeMemory::Serialize() const {
  model::ByteWriter w;
  const auto put_cell = [&](const Cell& c) {
    w.Put(c.x);
    w.Put(c.z);
  };
  const auto put_opt = [&](const std::optional<float>& f) {
    w.Put(static_cast<uint8_t>(f.has_value()));
    w.Put(f.value_or(0.0f));
  };
  put_cell(at_);
  std::vector<Cell> blocked(blocked_.begin(), blocked_.end());
  std::sort(blocked.begin(), blocked.end(), [](const Cell& a, const Cell& b) { return Less(a, b); });
  w.Put(static_cast<uint32_t>(blocked.size()));
  for (const Cell& c : blocked) put_cell(c);
  w.Put(static_cast<uint8_t>(holding_.has_value() ? (*holding_ ? 2 : 1) : 0));
  w.Put(hand_.held);
  w.Put(hand_.put);
  w.Put(hand_.put_into);
  w.Put(static_cast<uint8_t>(hand_.put_into_closed));
  put_opt(down_refused_at_);
  put_opt(up_refused_at_);
  const auto states = Sorted(state_arrivals_, [](const State& a, const State& b) { return Less(a, b); });
  w.Put(static_cast<uint32_t>(states.size()));
  for (const auto& [s, n] : states) {
    put_cell(s.cell);
    w.Put(s.heading);
    w.Put(n);
  }
  const auto cells = Sorted(cell_arrivals_, [](const Cell& a, const Cell& b) { return Less(a, b); });
  w.Put(static_cast<uint32_t>(cells.size()));
  for (const auto& [c, n] : cells) {
    put_cell(c);
    w.Put(n);
  }
  w.Put(static_cast<uint8_t>(last_state_.has_value()));
  put_cell(last_state_.value_or(State{}).cell);
  w.Put(last_state_.value_or(State{}).heading);
  for (const Put& p : puts_) {
    w.Put(p.object);
    w.Put(p.into);
  }
  w.Put(static_cast<uint8_t>(lit_));
  w.Put(static_cast<uint8_t>(put_at_.has_value()));
  put_cell(put_at_.value_or(State{}).cell);
  w.Put(put_at_.value_or(State{}).heading);
  return std::move(w.out());
}

bool OutcomeMemory::Parse(std::string_view bytes, OutcomeMemory* out) {
  model::ByteReader r(bytes);
  OutcomeMemory m;
  constexpr uint32_t kMaxEntries = 1u << 24;  // far beyond any episode's cells
  const auto get_cell = [&](Cell* c) { return r.Get(&c->x) && r.Get(&c->z); };
  const auto get_heading = [&](int* h) { return r.Get(h) && *h >= 0 && *h < 4; };
  const auto get_opt = [&](std::optional<float>* f) {
    bool has = false;
    float v = 0;
    if (!r.GetBool(&has) || !r.Get(&v)) return false;
    if (has) *f = v;
    return true;
  };
  uint32_t n = 0;
  if (!get_cell(&m.at_) || !r.Get(&n) || n > kMaxEntries) return false;
  for (uint32_t i = 0; i < n; ++i) {
    Cell c;
    if (!get_cell(&c)) return false;
    m.blocked_.insert(c);
  }
  uint8_t holding = 0;
  if (!r.Get(&holding) || holding > 2) return false;
  m.holding_ = holding == 0 ? std::nullopt : std::optional<bool>(holding == 2);
  if (!r.Get(&m.hand_.held) || !r.Get(&m.hand_.put) || !r.Get(&m.hand_.put_into) ||
      !r.GetBool(&m.hand_.put_into_closed) || !get_opt(&m.down_refused_at_) || !get_opt(&m.up_refused_at_) ||
      !r.Get(&n) || n > kMaxEntries) {
    return false;
  }
  for (uint32_t i = 0; i < n; ++i) {
    State s;
    int count = 0;
    if (!get_cell(&s.cell) || !get_heading(&s.heading) || !r.Get(&count) || count < 0) return false;
    m.state_arrivals_[s] = count;
  }
  if (!r.Get(&n) || n > kMaxEntries) return false;
  for (uint32_t i = 0; i < n; ++i) {
    Cell c;
    int count = 0;
    if (!get_cell(&c) || !r.Get(&count) || count < 0) return false;
    m.cell_arrivals_[c] = count;
  }
  bool has_last = false;
  State last;
  if (!r.GetBool(&has_last) || !get_cell(&last.cell) || !get_heading(&last.heading)) return false;
  if (has_last) m.last_state_ = last;
  // the puts, the lit flag and where the last put was came later: bytes
  // without them read as none
  if (!r.done()) {
    for (Put& p : m.puts_) {
      if (!r.Get(&p.object) || !r.Get(&p.into)) return false;
    }
    bool has_put_at = false;
    State put_at;
    if (!r.GetBool(&m.lit_) || !r.GetBool(&has_put_at) || !get_cell(&put_at.cell) ||
        !get_heading(&put_at.heading) || !r.done()) {
      return false;
    }
    if (has_put_at) m.put_at_ = put_at;
  }
  *out = std::move(m);
  return true;
}

}  // namespace embert::policy
