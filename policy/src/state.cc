// PolicyState's byte form. Layout, little-endian: "EMBP", u32 version, then
// the fields in declaration order (bytes.h); the outcome memory as its own
// Serialize() bytes.
#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "embert/model/byte_codec.h"
#include "embert/policy/policy.h"

namespace embert::policy {
namespace {

constexpr uint32_t kVersion = 1;

void PutChoice(model::ByteWriter& w, const model::ObjectChoice& c) {
  w.Put(c.view);
  w.Put(c.index);
  w.Put(c.prob);
}

bool GetChoice(model::ByteReader& r, const model::ModelConfig& c, model::ObjectChoice* o) {
  if (!r.Get(&o->view) || !r.Get(&o->index) || !r.Get(&o->prob)) return false;
  if (o->view == -1) return true;
  return o->view >= 0 && o->view < model::kNumViews && o->index >= 0 && o->index < c.total_objects();
}

template <typename T>
size_t VecBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

absl::Status Corrupt(const char* what) {
  return absl::InvalidArgumentError(absl::StrCat("policy state: ", what));
}

}  // namespace

size_t PolicyState::bytes() const {
  size_t n = sizeof(PolicyState) + goal.capacity() + VecBytes(tried) + memory.bytes() - sizeof(OutcomeMemory);
  for (const std::string& i : instructions) n += i.capacity();
  const model::StepOutput& o = last_network;
  n += VecBytes(o.action_logits) + VecBytes(o.action_probs) + VecBytes(o.object_logits) +
       VecBytes(o.receptacle_logits) + VecBytes(o.object_tags) + VecBytes(o.state);
  return n;
}

std::string PolicyState::Serialize() const {
  model::ByteWriter w;
  w.out() += "EMBP";
  w.Put(kVersion);
  w.PutStr(goal);
  w.Put(static_cast<uint32_t>(instructions.size()));
  for (const std::string& i : instructions) w.PutStr(i);
  w.Put(steps);
  w.Put(instruction);
  w.Put(last_action);
  w.Put(last_yaw_deg);
  w.Put(last_horizon_deg);
  w.Put(last_object_index);
  w.Put(last_object_tag);
  const model::StepOutput& o = last_network;
  w.Put(o.step);
  w.Put(o.action);
  w.PutVec(o.action_logits);
  w.PutVec(o.action_probs);
  PutChoice(w, o.object);
  PutChoice(w, o.navigation_target);
  PutChoice(w, o.receptacle);
  w.PutVec(o.object_logits);
  w.PutVec(o.receptacle_logits);
  w.PutVec(o.object_tags);
  w.Put(o.next_instruction_logit);
  w.Put(o.next_instruction_prob);
  w.Put(o.instruction_index);
  w.Put(static_cast<uint8_t>(o.advanced));
  w.PutVec(o.state);
  w.Put(last_front_count);
  w.PutVec(tried);
  w.PutStr(memory.Serialize());
  w.Put(stops_grounded);
  w.Put(instruction_at);
  w.Put(instruction_steps);
  w.Put(static_cast<uint8_t>(instruction_interacted));
  return std::move(w.out());
}

absl::StatusOr<PolicyState> PolicyState::Parse(std::string_view bytes, const model::ModelConfig& c) {
  model::ByteReader r(bytes);
  char magic[4];
  uint32_t version = 0;
  if (!r.Get(&magic) || std::string_view(magic, 4) != "EMBP") {
    return Corrupt("not a policy state (bad magic)");
  }
  if (!r.Get(&version) || version != kVersion) return Corrupt("unsupported version");
  PolicyState s;
  uint32_t count = 0;
  if (!r.GetStr(&s.goal, 1 << 20) || !r.Get(&count) || count == 0 || count > 100000) {
    return Corrupt("bad goal or instruction count");
  }
  s.instructions.resize(count);
  for (std::string& i : s.instructions) {
    if (!r.GetStr(&i, 1 << 20)) return Corrupt("truncated instructions");
  }
  model::StepOutput& o = s.last_network;
  const size_t n = static_cast<size_t>(c.total_objects());
  const size_t na = static_cast<size_t>(c.num_actions());
  const size_t h = static_cast<size_t>(c.hidden_size);
  std::string memory;
  bool advanced = false;
  const bool ok =
      r.Get(&s.steps) && r.Get(&s.instruction) && r.Get(&s.last_action) && r.Get(&s.last_yaw_deg) &&
      r.Get(&s.last_horizon_deg) && r.Get(&s.last_object_index) && r.Get(&s.last_object_tag) &&
      r.Get(&o.step) && r.Get(&o.action) && r.GetVec(&o.action_logits, na) && r.GetVec(&o.action_probs, na) &&
      GetChoice(r, c, &o.object) && GetChoice(r, c, &o.navigation_target) && GetChoice(r, c, &o.receptacle) &&
      r.GetVec(&o.object_logits, n) && r.GetVec(&o.receptacle_logits, n) && r.GetVec(&o.object_tags, n) &&
      r.Get(&o.next_instruction_logit) && r.Get(&o.next_instruction_prob) && r.Get(&o.instruction_index) &&
      r.GetBool(&advanced) && r.GetVec(&o.state, h) && r.Get(&s.last_front_count) &&
      r.GetVec(&s.tried, static_cast<size_t>(c.objects_per_view[0])) && r.GetStr(&memory, 1 << 30) &&
      r.Get(&s.stops_grounded) && r.Get(&s.instruction_at) && r.Get(&s.instruction_steps) &&
      r.GetBool(&s.instruction_interacted);
  if (!ok || !r.done()) return Corrupt("truncated or trailing bytes");
  o.advanced = advanced;
  if (!OutcomeMemory::Parse(memory, &s.memory)) return Corrupt("bad outcome memory");
  const int ni = static_cast<int>(count);
  const bool stepped = s.last_action >= 0;
  const bool network_ok = !stepped || (o.action_probs.size() == na && o.object_logits.size() == n &&
                                       o.action >= 0 && o.action < c.num_actions());
  if (s.steps < 0 || s.instruction < 0 || s.instruction >= ni || s.last_action < -1 ||
      s.last_action >= c.num_actions() || s.last_front_count < 0 ||
      s.last_front_count > c.objects_per_view[0] ||
      s.tried.size() != static_cast<size_t>(c.objects_per_view[0]) || s.last_object_index < -1 ||
      s.last_object_index >= c.objects_per_view[0] || !network_ok || s.stops_grounded < 0 ||
      s.instruction_steps < 0 || !std::isfinite(s.last_yaw_deg) || !std::isfinite(s.last_horizon_deg)) {
    return Corrupt("inconsistent state for this model");
  }
  return s;
}

}  // namespace embert::policy
