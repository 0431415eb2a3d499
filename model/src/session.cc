// Session accessors and the byte form of a session (Serialize / RestoreSession).
//
// Layout, little-endian: "EMBS", u32 version, u64 config fingerprint, then the
// fields of Session::State in declaration order; vectors are u32 count + items,
// strings u32 length + bytes.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "embert/model/byte_codec.h"
#include "model_impl.h"

namespace embert::model {
namespace {

constexpr uint32_t kVersion = 3;  // 2: mem_filled; 3: no recovery state (the policy keeps it)

using Writer = ByteWriter;
using Reader = ByteReader;

template <typename T>
size_t VecBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

absl::Status Corrupt(const char* what) {
  return absl::InvalidArgumentError(absl::StrCat("session bytes: ", what));
}

bool AllFinite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

}  // namespace

uint64_t ConfigFingerprint(const ModelConfig& config) {
  uint64_t h = 1469598103934665603ull;
  for (char ch : ModelConfigToJson(config)) {
    h ^= static_cast<uint8_t>(ch);
    h *= 1099511628211ull;
  }
  return h;
}

Session::Session() : state_(std::make_unique<State>()) {}
Session::~Session() = default;
Session::Session(Session&&) noexcept = default;
Session& Session::operator=(Session&&) noexcept = default;

int Session::step() const { return state_ ? state_->step : 0; }
int Session::instruction_index() const { return state_ ? state_->instruction : 0; }
int Session::num_instructions() const { return state_ ? static_cast<int>(state_->instructions.size()) : 0; }

size_t Session::bytes() const {
  if (!state_) return 0;
  const State& s = *state_;
  size_t n = sizeof(State);
  for (const std::string& i : s.instructions) n += i.capacity();
  for (const EncodedPair& p : s.tokens) n += VecBytes(p.ids) + VecBytes(p.type_ids);
  n += VecBytes(s.text_inputs) + VecBytes(s.sep_state) + VecBytes(s.mem_kv);
  return n;
}

std::string Session::Serialize() const {
  if (!state_) return {};
  const State& s = *state_;
  Writer w;
  w.out().reserve(64 + 4 * (s.text_inputs.size() + s.mem_kv.size()));
  w.out() += "EMBS";
  w.Put(kVersion);
  w.Put(s.config_fingerprint);
  w.Put(static_cast<uint32_t>(s.instructions.size()));
  for (size_t i = 0; i < s.instructions.size(); ++i) {
    w.PutStr(s.instructions[i]);
    w.PutVec(s.tokens[i].ids);
    w.PutVec(s.tokens[i].type_ids);
  }
  w.Put(s.instruction);
  w.Put(s.step);
  w.Put(s.prev_action);
  w.Put(s.cache_instruction);
  w.Put(s.text_rows);
  w.PutVec(s.text_inputs);
  w.PutVec(s.sep_state);
  w.Put(s.mem_head);
  w.Put(s.mem_filled);
  w.PutVec(s.mem_kv);
  return std::move(w.out());
}

absl::StatusOr<Session> Model::RestoreSession(const std::string& bytes) const {
  const ModelConfig& c = impl_->config;
  Reader r(bytes);
  char magic[4];
  uint32_t version = 0;
  uint64_t fingerprint = 0;
  if (!r.Get(&magic) || std::memcmp(magic, "EMBS", 4) != 0)
    return Corrupt("not a serialized session (bad magic)");
  if (!r.Get(&version) || version != kVersion) return Corrupt("unsupported version");
  if (!r.Get(&fingerprint)) return Corrupt("truncated");
  if (fingerprint != impl_->fingerprint) {
    return absl::InvalidArgumentError("session bytes: made by a model with a different config");
  }
  Session session;
  Session::State& s = *session.state_;
  s.config_fingerprint = fingerprint;
  uint32_t count = 0;
  if (!r.Get(&count) || count == 0 || count > 100000) return Corrupt("bad instruction count");
  const size_t max_len = static_cast<size_t>(c.max_text_length);
  size_t longest = 0;
  for (uint32_t i = 0; i < count; ++i) {
    std::string ins;
    EncodedPair p;
    if (!r.GetStr(&ins, 1 << 20) || !r.GetVec(&p.ids, max_len) || !r.GetVec(&p.type_ids, max_len)) {
      return Corrupt("truncated instructions");
    }
    if (p.ids.size() < 3 || p.ids.size() != p.type_ids.size()) return Corrupt("bad token sequence");
    for (size_t k = 0; k < p.ids.size(); ++k) {
      if (p.ids[k] < 0 || p.ids[k] >= c.vocab_size || p.type_ids[k] < 0 ||
          p.type_ids[k] >= c.type_vocab_size) {
        return Corrupt("token id out of range");
      }
    }
    longest = std::max(longest, p.ids.size());
    s.instructions.push_back(std::move(ins));
    s.tokens.push_back(std::move(p));
  }
  const size_t h = static_cast<size_t>(c.hidden_size);
  const size_t mem =
      static_cast<size_t>(c.decoder_layers) * 2 * c.decoder_mem_len * c.decoder_heads * c.decoder_head_dim;
  s.text_inputs.reserve(static_cast<size_t>(c.num_hidden_layers) * (longest - 1) * h);
  const bool ok = r.Get(&s.instruction) && r.Get(&s.step) && r.Get(&s.prev_action) &&
                  r.Get(&s.cache_instruction) && r.Get(&s.text_rows) &&
                  r.GetVec(&s.text_inputs, static_cast<size_t>(c.num_hidden_layers) * max_len * h) &&
                  r.GetVec(&s.sep_state, h) && r.Get(&s.mem_head) && r.Get(&s.mem_filled) &&
                  r.GetVec(&s.mem_kv, mem);
  if (!ok || !r.done()) return Corrupt("truncated or trailing bytes");
  const int ni = static_cast<int>(count);
  const bool cache_ok =
      s.cache_instruction == -1 ||
      (s.cache_instruction >= 0 && s.cache_instruction < ni &&
       s.text_rows == static_cast<int>(s.tokens[static_cast<size_t>(s.cache_instruction)].ids.size()) - 1 &&
       s.text_inputs.size() == static_cast<size_t>(c.num_hidden_layers) * s.text_rows * h &&
       s.sep_state.size() == h);
  if (s.instruction < 0 || s.instruction >= ni || s.step < 0 || s.prev_action < 0 ||
      s.prev_action > c.num_actions() || !cache_ok || s.mem_head < 0 || s.mem_head >= c.decoder_mem_len ||
      s.mem_filled < 0 || s.mem_filled > c.decoder_mem_len || s.mem_kv.size() != mem) {
    return Corrupt("inconsistent state for this model");
  }
  // no step writes NaN or inf into a session; bytes that hold one would poison every later step
  if (!AllFinite(s.text_inputs) || !AllFinite(s.sep_state) || !AllFinite(s.mem_kv)) {
    return Corrupt("a non-finite value in the cached state");
  }
  return session;
}

}  // namespace embert::model
