#include "embert/rpc/task_name.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "embert/rpc/quoted_value.h"

namespace embert::rpc {
namespace {

namespace fs = std::filesystem;

constexpr char kForms[] =
    "<split>/<task>/<trial>, generated/<split>/<seed>[/<task_type>], or the path of a trial folder or its "
    "traj_data.json";

// printable ASCII, not "." or "..", no slash: what a ref's parts may be
bool IsFolderName(absl::string_view part) {
  if (part.empty() || part.size() > 255 || part == "." || part == "..") return false;
  for (char c : part) {
    if (c < 0x20 || c > 0x7e || c == '/' || c == '\\') return false;
  }
  return true;
}

std::string Shown(absl::string_view name) { return QuotedValue(std::string_view(name.data(), name.size())); }

absl::Status Invalid(absl::string_view field, absl::string_view name, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(field, " = ", Shown(name), " ", why));
}

absl::StatusOr<TaskName> ParseGenerated(absl::string_view field, absl::string_view name) {
  const std::vector<absl::string_view> parts = absl::StrSplit(name, '/');
  TaskName t;
  t.generated = true;
  bool ok = (parts.size() == 3 || parts.size() == 4) && absl::SimpleAtoi(parts[2], &t.seed);
  for (absl::string_view p : parts) ok = ok && IsFolderName(p);
  if (!ok) return Invalid(field, name, "is not generated/<split>/<seed>[/<task_type>] (seed a number >= 0)");
  t.split = std::string(parts[1]);
  if (parts.size() == 4) t.task_type = std::string(parts[3]);
  t.ref = absl::StrCat("generated/", t.split, "/", t.seed, t.task_type.empty() ? "" : "/", t.task_type);
  return t;
}

absl::StatusOr<TaskName> ParsePath(absl::string_view field, absl::string_view name) {
  std::error_code ec;
  fs::path dir = fs::absolute(fs::path(std::string(name)), ec).lexically_normal();
  if (!dir.has_filename()) dir = dir.parent_path();  // a trailing slash
  if (dir.filename() == "traj_data.json") dir = dir.parent_path();
  if (ec || !fs::is_regular_file(dir / "traj_data.json", ec)) {
    return absl::NotFoundError(absl::StrCat(field, " = ", Shown(name), ": no traj_data.json there"));
  }
  TaskName t;
  t.trial_dir = dir.string();
  const fs::path task = dir.parent_path();
  t.split = task.parent_path().filename().string();
  t.ref = absl::StrCat(t.split, "/", task.filename().string(), "/", dir.filename().string());
  return t;
}

}  // namespace

std::string TaskName::TrajDataPath(const std::string& alfred_root) const {
  if (!trial_dir.empty()) return (fs::path(trial_dir) / "traj_data.json").string();
  return (fs::path(alfred_root) / "json_2.1.0" / ref / "traj_data.json").string();
}

absl::StatusOr<TaskName> ParseTaskName(absl::string_view field, absl::string_view name) {
  if (absl::StartsWith(name, "generated/")) return ParseGenerated(field, name);
  std::error_code ec;
  const bool looks_like_path = absl::StartsWith(name, "/") || absl::StartsWith(name, ".") ||
                               absl::EndsWith(name, "traj_data.json") ||
                               fs::exists(fs::path(std::string(name)), ec);
  if (looks_like_path) return ParsePath(field, name);
  const std::vector<absl::string_view> parts = absl::StrSplit(name, '/');
  bool ok = parts.size() == 3;
  for (absl::string_view p : parts) ok = ok && IsFolderName(p);
  if (!ok) return Invalid(field, name, absl::StrCat("is not ", kForms));
  TaskName t;
  t.ref = std::string(name);
  t.split = std::string(parts[0]);
  return t;
}

}  // namespace embert::rpc
