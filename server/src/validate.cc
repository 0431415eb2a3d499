#include "embert/server/validate.h"

#include <cmath>
#include <cstdint>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"

namespace embert::server {
namespace {

constexpr uint32_t kDefaultFrame = 300;

absl::Status Invalid(const std::string& message) { return absl::InvalidArgumentError(message); }

// 1 to kMaxPolicyOptionBytes bytes of printable ASCII: a policy name, option key or value
bool IsShortPrintable(const std::string& s) {
  if (s.empty() || s.size() > kMaxPolicyOptionBytes) return false;
  for (char c : s) {
    if (c < 0x20 || c > 0x7e) return false;
  }
  return true;
}

std::string DetectionPath(int v, int d) {
  return absl::StrCat("panorama.views[", v, "].detections[", d, "]");
}

// value must be finite and inside [lo, hi]
absl::Status CheckFloat(const std::string& field, float value, float lo, float hi) {
  if (!std::isfinite(value)) return Invalid(absl::StrCat(field, " = ", value, " is not finite"));
  if (value < lo || value > hi) {
    return Invalid(absl::StrCat(field, " = ", value, " is outside [", lo, ", ", hi, "]"));
  }
  return absl::OkStatus();
}

absl::Status CheckMask(int v, int d, const v1::Mask& mask, int64_t pixels) {
  const auto& rle = mask.rle();
  if (rle.size() % 2 != 0) {
    return Invalid(absl::StrCat(DetectionPath(v, d), ".mask.rle has ", rle.size(),
                                " values; it must hold (start, length) pairs"));
  }
  int64_t end = 0;
  for (int i = 0; i < rle.size(); i += 2) {
    int64_t start = rle[i];
    int64_t length = rle[i + 1];
    if (start < end) {
      return Invalid(absl::StrCat(DetectionPath(v, d), ".mask.rle[", i, "] = ", start,
                                  " overlaps or precedes the previous run ending at ", end));
    }
    end = start + length;
    if (end > pixels) {
      return Invalid(absl::StrCat(DetectionPath(v, d), ".mask.rle run ", i / 2, " ends at ", end,
                                  ", past the frame's ", pixels, " pixels"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckDetection(int v, int d, const v1::Detection& det, const model::ModelConfig& m, float width,
                            float height) {
  if (!det.has_box()) return Invalid(absl::StrCat(DetectionPath(v, d), ".box is missing"));
  const v1::Box& b = det.box();
  std::string box = DetectionPath(v, d) + ".box";
  if (auto s = CheckFloat(box + ".x1", b.x1(), 0, width); !s.ok()) return s;
  if (auto s = CheckFloat(box + ".y1", b.y1(), 0, height); !s.ok()) return s;
  if (auto s = CheckFloat(box + ".x2", b.x2(), b.x1(), width); !s.ok()) return s;
  if (auto s = CheckFloat(box + ".y2", b.y2(), b.y1(), height); !s.ok()) return s;
  if (auto s = CheckFloat(DetectionPath(v, d) + ".score", det.score(), 0, 1); !s.ok()) return s;
  if (det.features_size() != m.visual_feature_dim) {
    return Invalid(absl::StrCat(DetectionPath(v, d), ".features has ", det.features_size(),
                                " values; the model's visual_feature_dim is ", m.visual_feature_dim));
  }
  const float* f = det.features().data();
  for (int i = 0; i < det.features_size(); ++i) {
    // a finite but huge feature overflows the network (1e20 gave NaN outputs)
    if (!std::isfinite(f[i]) || std::fabs(f[i]) > kMaxFeatureMagnitude) {
      if (auto s = CheckFloat(absl::StrCat(DetectionPath(v, d), ".features[", i, "]"), f[i],
                              -kMaxFeatureMagnitude, kMaxFeatureMagnitude);
          !s.ok()) {
        return s;
      }
    }
  }
  if (det.has_mask()) {
    int64_t pixels = static_cast<int64_t>(width) * static_cast<int64_t>(height);
    if (auto s = CheckMask(v, d, det.mask(), pixels); !s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateSessionId(const std::string& id) {
  bool ok = id.size() == 32;
  for (char c : id) ok = ok && ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
  if (!ok) {
    return Invalid(absl::StrCat("session_id = ", rpc::QuotedValue(id), " is not 32 lower-case hex digits"));
  }
  return absl::OkStatus();
}

absl::Status ValidateCreateSession(const v1::CreateSessionRequest& r, const ServerConfig& c) {
  int64_t size = static_cast<int64_t>(r.ByteSizeLong());
  if (size > c.max_message_bytes) {
    return Invalid(
        absl::StrCat("request size ", size, " bytes exceeds max_message_bytes ", c.max_message_bytes));
  }
  // a proposed id is held to the form of the server's own
  if (!r.session_id().empty()) {
    if (auto s = ValidateSessionId(r.session_id()); !s.ok()) return s;
  }
  if (r.goal().empty())
    return Invalid("goal is empty; it must have 1 to " + std::to_string(c.max_goal_chars) + " chars");
  if (static_cast<int64_t>(r.goal().size()) > c.max_goal_chars) {
    return Invalid(absl::StrCat("goal has ", r.goal().size(), " chars; the limit is ", c.max_goal_chars));
  }
  if (r.instructions_size() < 1 || r.instructions_size() > c.max_instructions) {
    return Invalid(absl::StrCat("instructions has ", r.instructions_size(), " entries; it must have 1 to ",
                                c.max_instructions));
  }
  for (int i = 0; i < r.instructions_size(); ++i) {
    const std::string& s = r.instructions(i);
    if (s.empty() || static_cast<int64_t>(s.size()) > c.max_instruction_chars) {
      return Invalid(absl::StrCat("instructions[", i, "] has ", s.size(), " chars; it must have 1 to ",
                                  c.max_instruction_chars));
    }
  }
  for (const auto& [key, value] : r.options().policy_options()) {
    if (!IsShortPrintable(key)) {
      return Invalid(absl::StrCat("options.policy_options key ", rpc::QuotedValue(key), " is not 1 to ",
                                  kMaxPolicyOptionBytes, " printable ASCII bytes"));
    }
    if (!IsShortPrintable(value)) {
      return Invalid(absl::StrCat("options.policy_options[", key, "] = ", rpc::QuotedValue(value),
                                  " is not 1 to ", kMaxPolicyOptionBytes, " printable ASCII bytes"));
    }
  }
  if (!r.options().policy().empty() && !IsShortPrintable(r.options().policy())) {
    return Invalid(absl::StrCat("options.policy = ", rpc::QuotedValue(r.options().policy()), " is not 1 to ",
                                kMaxPolicyOptionBytes, " printable ASCII bytes"));
  }
  if (r.options().idle_timeout_s() > static_cast<uint32_t>(c.idle_timeout_s)) {
    return Invalid(absl::StrCat("options.idle_timeout_s = ", r.options().idle_timeout_s(),
                                " exceeds the server's idle_timeout_s ", c.idle_timeout_s));
  }
  return absl::OkStatus();
}

absl::Status ValidatePanorama(const v1::Panorama& p, const model::ModelConfig& m) {
  if (p.views_size() != 4) {
    return Invalid(absl::StrCat("panorama.views has ", p.views_size(),
                                " views; exactly 4 are needed (front, right, back, left)"));
  }
  // compared as the proto's uint32, never narrowed first
  const uint32_t width = p.width() == 0 ? kDefaultFrame : p.width();
  const uint32_t height = p.height() == 0 ? kDefaultFrame : p.height();
  if (width != static_cast<uint32_t>(m.image_width)) {
    return Invalid(absl::StrCat("panorama.width = ", p.width(), " differs from the model's image_width ",
                                m.image_width, " (0 means 300)"));
  }
  if (height != static_cast<uint32_t>(m.image_height)) {
    return Invalid(absl::StrCat("panorama.height = ", p.height(), " differs from the model's image_height ",
                                m.image_height, " (0 means 300)"));
  }
  if (auto s = CheckFloat("panorama.agent_yaw_deg", p.agent_yaw_deg(), -360, 360); !s.ok()) return s;
  if (auto s = CheckFloat("panorama.camera_horizon_deg", p.camera_horizon_deg(), -30, 60); !s.ok()) {
    return s;
  }
  for (int v = 0; v < 4; ++v) {
    const v1::PanoramaView& view = p.views(v);
    if (view.detections_size() > m.objects_per_view[v]) {
      return Invalid(absl::StrCat("panorama.views[", v, "].detections has ", view.detections_size(),
                                  " entries; the model's limit for this view is ", m.objects_per_view[v]));
    }
    for (int d = 0; d < view.detections_size(); ++d) {
      if (auto s = CheckDetection(v, d, view.detections(d), m, static_cast<float>(width),
                                  static_cast<float>(height));
          !s.ok()) {
        return s;
      }
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateStepRequest(const v1::StepRequest& r, const ServerConfig& c,
                                 const model::ModelConfig& m) {
  int64_t size = static_cast<int64_t>(r.ByteSizeLong());
  if (size > c.max_message_bytes) {
    return Invalid(
        absl::StrCat("request size ", size, " bytes exceeds max_message_bytes ", c.max_message_bytes));
  }
  if (auto s = ValidateSessionId(r.session_id()); !s.ok()) return s;
  if (!r.has_panorama()) return Invalid("panorama is missing; every step needs one");
  if (auto s = ValidatePanorama(r.panorama(), m); !s.ok()) return s;
  if (r.has_last_action_result()) {
    int a = r.last_action_result().action();
    if (!v1::Action_IsValid(a)) {
      return Invalid(absl::StrCat("last_action_result.action = ", a, " is not an Action value (0 to ",
                                  v1::Action_MAX, ")"));
    }
  }
  return absl::OkStatus();
}

}  // namespace embert::server
