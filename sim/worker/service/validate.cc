#include "service/validate.h"

#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"

namespace embert::sim_worker {

std::optional<sim::ActionType> FromProtoAction(v1::Action a) {
  // both enums list the 13 actions in ALFRED's order; proto 0 is "unspecified"
  const int i = static_cast<int>(a);
  if (i < 1 || i > sim::kNumActionTypes) return std::nullopt;
  return static_cast<sim::ActionType>(i - 1);
}

v1::Action ToProtoAction(sim::ActionType a) { return static_cast<v1::Action>(static_cast<int>(a) + 1); }

absl::Status ValidateEpisodeId(const std::string& id) {
  if (id.empty()) return absl::InvalidArgumentError("episode_id is empty");
  if (id.size() > kMaxIdLength) {
    return absl::InvalidArgumentError(
        absl::StrCat("episode_id is ", id.size(), " bytes; the limit is ", kMaxIdLength));
  }
  return absl::OkStatus();
}

absl::Status ValidateListTasks(const v1::ListTasksRequest& r) {
  if (r.split().empty()) return absl::InvalidArgumentError("split is empty");
  if (r.split().rfind("generated/", 0) != 0) {
    if (r.limit() > kMaxListLimit) {
      return absl::InvalidArgumentError(absl::StrCat("limit = ", r.limit(), " is above ", kMaxListLimit));
    }
    return absl::OkStatus();
  }
  if (r.limit() > kMaxGeneratedListLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit = ", r.limit(), " is above ", kMaxGeneratedListLimit, " for a generated split"));
  }
  if (r.offset() != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("offset = ", r.offset(), " must be 0 for a generated split (it pages by seed)"));
  }
  const uint64_t count = r.limit() > 0 ? r.limit() : kDefaultGeneratedListLimit;
  if (r.seed() > std::numeric_limits<uint64_t>::max() - (count - 1)) {
    return absl::InvalidArgumentError(absl::StrCat("seed = ", r.seed(), " with ", count,
                                                   " tasks passes the largest seed ",
                                                   std::numeric_limits<uint64_t>::max()));
  }
  return absl::OkStatus();
}

absl::Status ValidateCreateEpisode(const v1::CreateEpisodeRequest& r, int server_idle_timeout_s) {
  const std::string& id = r.episode_id();
  // a proposed id is held to the form of the server's own
  if (!id.empty() && (id.size() != 32 || id.find_first_not_of("0123456789abcdef") != std::string::npos)) {
    return absl::InvalidArgumentError(
        absl::StrCat("episode_id = ", rpc::QuotedValue(id), " is not 32 lower-case hex digits"));
  }
  if (r.task().source_case() == v1::TaskRef::SOURCE_NOT_SET) {
    return absl::InvalidArgumentError("task is not set (task.alfred or task.generated)");
  }
  const v1::EpisodeOptions& o = r.options();
  if (o.max_steps() > kMaxStepsLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("options.max_steps = ", o.max_steps(), " is above ", kMaxStepsLimit));
  }
  if (o.max_failures() > kMaxFailuresLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("options.max_failures = ", o.max_failures(), " is above ", kMaxFailuresLimit));
  }
  if (o.idle_timeout_s() > static_cast<uint32_t>(server_idle_timeout_s)) {
    return absl::InvalidArgumentError(absl::StrCat("options.idle_timeout_s = ", o.idle_timeout_s(),
                                                   " is above the server's ", server_idle_timeout_s));
  }
  return absl::OkStatus();
}

absl::StatusOr<CheckedAct> ValidateAct(const v1::ActRequest& r, int width, int height) {
  if (absl::Status s = ValidateEpisodeId(r.episode_id()); !s.ok()) return s;
  std::optional<sim::ActionType> type = FromProtoAction(r.action());
  if (!type) {
    return absl::InvalidArgumentError(absl::StrCat("action = ", static_cast<int>(r.action()),
                                                   " is not one of the 13 actions [1, ", sim::kNumActionTypes,
                                                   "]"));
  }
  if (r.object_id().size() > kMaxObjectIdLength) {
    return absl::InvalidArgumentError(
        absl::StrCat("object_id is ", r.object_id().size(), " bytes; the limit is ", kMaxObjectIdLength));
  }
  CheckedAct out;
  out.type = *type;
  if (r.has_mask() && r.object_id().empty()) {
    std::vector<int64_t> flat(r.mask().rle().begin(), r.mask().rle().end());
    absl::StatusOr<sim::PixelMask> mask = sim::DecodeMaskPairs(flat, width, height);
    if (!mask.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("mask.rle: ", mask.status().message()));
    }
    out.mask = std::move(*mask);
  }
  return out;
}

}  // namespace embert::sim_worker
