#include "service/episode_journal.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "embert/rpc/record_log.h"

namespace embert::sim_worker {
namespace {

std::string Frame(const state::v1::EpisodeRecord& record) {
  return rpc::FrameRecord(record.SerializeAsString());
}

}  // namespace

absl::StatusOr<std::unique_ptr<EpisodeJournal>> EpisodeJournal::Open(const std::string& state_dir,
                                                                     bool sync) {
  const std::string dir = state_dir + "/episodes";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return absl::UnavailableError(absl::StrCat("state_dir: cannot create '", dir, "': ", ec.message()));
  if (access(dir.c_str(), W_OK | X_OK) != 0) {
    return absl::UnavailableError(
        absl::StrCat("state_dir: cannot write to '", dir, "': ", std::strerror(errno)));
  }
  return std::unique_ptr<EpisodeJournal>(new EpisodeJournal(dir, sync));
}

std::string EpisodeJournal::PathOf(const std::string& id) const {
  return absl::StrCat(dir_, "/", id, ".log");
}

absl::Status EpisodeJournal::Start(const state::v1::EpisodeStart& start) {
  state::v1::EpisodeRecord r;
  r.set_format(kEpisodeRecordFormat);
  *r.mutable_start() = start;
  const std::string frame = Frame(r);
  absl::MutexLock l(&mu_);
  if (absl::Status s = rpc::ReplaceFile(PathOf(start.episode_id()), frame, sync_); !s.ok()) return s;
  open_.insert(start.episode_id());
  bytes_ += static_cast<int64_t>(frame.size());
  return absl::OkStatus();
}

absl::Status EpisodeJournal::Act(const std::string& id, const v1::ActRequest& act) {
  state::v1::EpisodeRecord r;
  r.set_format(kEpisodeRecordFormat);
  *r.mutable_act() = act;
  const std::string frame = Frame(r);
  absl::MutexLock l(&mu_);
  if (!open_.contains(id)) return absl::OkStatus();
  if (absl::Status s = rpc::AppendToFile(PathOf(id), frame, sync_); !s.ok()) return s;
  bytes_ += static_cast<int64_t>(frame.size());
  return absl::OkStatus();
}

void EpisodeJournal::Remove(const std::string& id) {
  absl::MutexLock l(&mu_);
  open_.erase(id);
  std::error_code ec;
  const auto size = std::filesystem::file_size(PathOf(id), ec);
  if (!ec) bytes_ -= static_cast<int64_t>(size);
  unlink(PathOf(id).c_str());
}

EpisodeJournal::Loaded EpisodeJournal::Load() {
  Loaded loaded;
  std::error_code ec;
  for (const auto& file : std::filesystem::directory_iterator(dir_, ec)) {
    const std::string path = file.path().string(), name = file.path().filename().string();
    if (file.path().extension() == ".tmp") {
      std::filesystem::remove(file.path(), ec);
      continue;
    }
    if (file.path().extension() != ".log") continue;
    const std::string id = file.path().stem().string();
    const std::string bytes = rpc::ReadFileBytes(path);
    size_t good_bytes = 0;
    std::string error;
    std::vector<std::string> payloads = rpc::ParseFrames(bytes, &good_bytes, &error);
    Stored stored;
    size_t used = 0, kept = 0;  // bytes of the records taken, and how many
    for (const std::string& payload : payloads) {
      state::v1::EpisodeRecord r;
      const bool parsed = r.ParseFromString(payload) && r.format() == kEpisodeRecordFormat;
      const bool fits = parsed && (kept == 0 ? r.has_start() && r.start().episode_id() == id : r.has_act());
      if (!fits) {
        error = absl::StrCat("the record at byte ", used, " is not ",
                             kept == 0 ? "the start of episode " + id : std::string("an action"));
        break;
      }
      if (kept == 0) {
        stored.start = std::move(*r.mutable_start());
      } else {
        stored.acts.push_back(std::move(*r.mutable_act()));
      }
      used += rpc::kRecordHeaderBytes + payload.size();
      ++kept;
    }
    if (kept == 0) {
      loaded.dropped.push_back(absl::StrCat(name, ": ", error.empty() ? "no record" : error));
      unlink(path.c_str());
      continue;
    }
    if (!error.empty()) {
      // the actions before the bad record stand; the log is cut back to them
      if (absl::Status s = rpc::ReplaceFile(path, bytes.substr(0, used), sync_); !s.ok()) {
        loaded.dropped.push_back(absl::StrCat(name, ": ", error, "; ", s.message()));
        unlink(path.c_str());
        continue;
      }
      loaded.repaired.push_back(absl::StrCat(name, ": ", error, "; restored to step ", stored.acts.size()));
    }
    absl::MutexLock l(&mu_);
    open_.insert(id);
    bytes_ += static_cast<int64_t>(used);
    loaded.episodes.push_back(std::move(stored));
  }
  return loaded;
}

int64_t EpisodeJournal::bytes() const {
  absl::MutexLock l(&mu_);
  return bytes_;
}

}  // namespace embert::sim_worker
