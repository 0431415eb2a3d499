#include "embert/server/session_store.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/rpc/record_log.h"
#include "spdlog/spdlog.h"

namespace embert::server {

std::string FrameRecord(const state::v1::SessionRecord& record) {
  return rpc::FrameRecord(record.SerializeAsString());
}

bool MakePatch(const std::string& base, const std::string& now, state::v1::SessionRecord* patch) {
  if (base.size() != now.size() || now.empty()) return false;
  // changed 64-byte blocks, runs closer than a block apart merged
  constexpr size_t kBlock = 64;
  std::vector<std::pair<size_t, size_t>> runs;  // [begin, end)
  size_t changed = 0;
  for (size_t at = 0; at < now.size(); at += kBlock) {
    const size_t n = std::min(kBlock, now.size() - at);
    if (std::memcmp(base.data() + at, now.data() + at, n) == 0) continue;
    if (!runs.empty() && at - runs.back().second <= kBlock) {
      changed += at + n - runs.back().second;
      runs.back().second = at + n;
    } else {
      runs.emplace_back(at, at + n);
      changed += n;
    }
  }
  if (changed * 2 > now.size()) return false;  // not worth a patch
  for (const auto& [begin, end] : runs) {
    state::v1::StatePatch* p = patch->add_model_patches();
    p->set_offset(begin);
    p->set_data(now.data() + begin, end - begin);
  }
  return true;
}

ParsedLog ParseLog(const std::string& bytes) {
  ParsedLog out;
  std::vector<std::string> payloads = rpc::ParseFrames(bytes, &out.good_bytes, &out.error);
  std::string state;  // the model state after the records read so far
  size_t at = 0;      // where the record being read starts
  for (const std::string& payload : payloads) {
    state::v1::SessionRecord record;
    if (!record.ParseFromString(payload) || record.format() != kSessionRecordFormat) {
      out.error = absl::StrCat("the record at byte ", at, " is not a session record of format ",
                               kSessionRecordFormat);
      break;
    }
    // a full record holds model_state_size bytes; a patch record none (and no patches at all
    // when the step left the model's state as it was: a step the policy took without the network)
    if (record.model_state().size() == record.model_state_size()) {
      state = record.model_state();
    } else {
      bool fits = out.records > 0 && state.size() == record.model_state_size();
      for (const state::v1::StatePatch& p : record.model_patches()) {
        fits = fits && p.offset() <= state.size() && p.data().size() <= state.size() - p.offset();
        if (fits) state.replace(p.offset(), p.data().size(), p.data());
      }
      if (!fits) {
        out.error = absl::StrCat("the patch record at byte ", at, " does not fit the state before it (",
                                 state.size(), " bytes, the patch's ", record.model_state_size(), ")");
        break;
      }
    }
    record.clear_model_patches();
    out.last = std::move(record);
    out.records++;
    at += rpc::kRecordHeaderBytes + payload.size();
  }
  if (out.last.has_value()) out.last->set_model_state(std::move(state));
  out.good_bytes = std::min(out.good_bytes, at);
  return out;
}

absl::StatusOr<std::unique_ptr<SessionStore>> SessionStore::Open(const std::string& dir,
                                                                 Durability durability) {
  const std::string sessions = dir + "/sessions";
  std::error_code ec;
  std::filesystem::create_directories(sessions, ec);
  if (ec) {
    return absl::UnavailableError(absl::StrCat("state_dir: cannot create '", sessions, "': ", ec.message()));
  }
  if (access(sessions.c_str(), W_OK | X_OK) != 0) {
    return absl::UnavailableError(
        absl::StrCat("state_dir: cannot write to '", sessions, "': ", std::strerror(errno)));
  }
  return std::unique_ptr<SessionStore>(new SessionStore(sessions, durability));
}

SessionStore::~SessionStore() { Sync(); }

std::string SessionStore::PathOf(const std::string& id) const { return absl::StrCat(dir_, "/", id, ".log"); }

std::shared_ptr<SessionStore::Log> SessionStore::LogOf(const std::string& id, bool create) {
  absl::MutexLock l(&mu_);
  auto it = logs_.find(id);
  if (it != logs_.end()) return it->second;
  if (!create) return nullptr;
  auto log = std::make_shared<Log>();
  logs_[id] = log;
  return log;
}

void SessionStore::SyncFile(const std::string& path) {
  if (!rpc::SyncPath(path)) return;  // removed since it was written
  absl::MutexLock l(&mu_);
  ++syncs_;
}

absl::Status SessionStore::Rewrite(const std::string& path, const std::string& frame) {
  // durability = interval syncs nothing before the answer; the interval thread syncs it later
  const bool sync = durability_ == Durability::kStep;
  if (absl::Status s = rpc::ReplaceFile(path, frame, sync); !s.ok()) return s;
  if (!sync) return absl::OkStatus();
  absl::MutexLock l(&mu_);
  syncs_ += 2;
  return absl::OkStatus();
}

absl::Status SessionStore::Append(state::v1::SessionRecord record) {
  const std::string& id = record.session_id();
  std::shared_ptr<Log> log = LogOf(id, /*create=*/record.steps() == 0 && !record.has_last_response());
  if (log == nullptr) return absl::OkStatus();  // removed (closed or expired) before this step finished
  const std::string path = PathOf(id);
  absl::MutexLock l(&log->mu);
  if (log->removed) return absl::OkStatus();
  const int64_t before = log->bytes;
  std::string model_state = std::move(*record.mutable_model_state());
  record.set_model_state_size(model_state.size());
  const bool patched = log->records > 0 && log->records < kMaxRecords &&
                       log->patch_bytes < static_cast<int64_t>(log->base.size()) &&
                       MakePatch(log->base, model_state, &record);
  if (!patched) record.set_model_state(model_state);
  const std::string frame = FrameRecord(record);
  if (log->records > 0 && !patched) {
    // the patches have outgrown a full record: the log becomes the latest state alone
    if (absl::Status s = Rewrite(path, frame); !s.ok()) return s;
    log->records = 1;
    log->bytes = static_cast<int64_t>(frame.size());
    log->patch_bytes = 0;
  } else {
    if (absl::Status s = rpc::AppendToFile(path, frame, durability_ == Durability::kStep); !s.ok()) return s;
    log->records++;
    log->bytes += static_cast<int64_t>(frame.size());
    if (patched) log->patch_bytes += static_cast<int64_t>(frame.size());
  }
  log->base = std::move(model_state);
  absl::MutexLock g(&mu_);
  bytes_ += log->bytes - before;
  if (durability_ == Durability::kStep) {
    ++syncs_;
  } else {
    dirty_.insert(id);
  }
  return absl::OkStatus();
}

void SessionStore::Remove(const std::string& id) {
  std::shared_ptr<Log> log;
  {
    absl::MutexLock l(&mu_);
    auto it = logs_.find(id);
    if (it != logs_.end()) {
      log = std::move(it->second);
      logs_.erase(it);
    }
    dirty_.erase(id);
  }
  int64_t freed = 0;
  if (log != nullptr) {
    absl::MutexLock l(&log->mu);
    log->removed = true;
    freed = log->bytes;
  }
  unlink(PathOf(id).c_str());
  absl::MutexLock l(&mu_);
  bytes_ -= freed;
}

void SessionStore::Sync() {
  absl::flat_hash_set<std::string> dirty;
  {
    absl::MutexLock l(&mu_);
    dirty.swap(dirty_);
  }
  for (const std::string& id : dirty) SyncFile(PathOf(id));
}

SessionStore::Loaded SessionStore::Load() {
  Loaded loaded;
  std::error_code ec;
  for (const auto& file : std::filesystem::directory_iterator(dir_, ec)) {
    const std::string path = file.path().string();
    const std::string name = file.path().filename().string();
    if (file.path().extension() == ".tmp") {  // a compaction that did not finish: the .log is whole
      std::filesystem::remove(file.path(), ec);
      continue;
    }
    if (file.path().extension() != ".log") continue;
    const std::string id = file.path().stem().string();
    const std::string bytes = rpc::ReadFileBytes(path);
    ParsedLog parsed = ParseLog(bytes);
    if (parsed.last.has_value() && parsed.last->session_id() != id) {
      parsed.error = absl::StrCat("its records are of session ", parsed.last->session_id());
      parsed.last.reset();
    }
    if (!parsed.last.has_value()) {
      loaded.dropped.push_back(absl::StrCat(name, ": ", parsed.error.empty() ? "no record" : parsed.error));
      unlink(path.c_str());
      continue;
    }
    state::v1::SessionRecord& last = *parsed.last;
    last.set_model_state_size(last.model_state().size());
    if (!parsed.error.empty()) {
      // cut the bad tail off: the log is the latest good state alone
      const std::string frame = FrameRecord(last);
      if (absl::Status s = Rewrite(path, frame); !s.ok()) {
        loaded.dropped.push_back(absl::StrCat(name, ": ", parsed.error, "; ", s.message()));
        unlink(path.c_str());
        continue;
      }
      loaded.repaired.push_back(absl::StrCat(name, ": ", parsed.error, "; restored to step ", last.steps()));
      parsed.records = 1;
      parsed.good_bytes = frame.size();
    }
    std::shared_ptr<Log> log = LogOf(id, /*create=*/true);
    {
      absl::MutexLock l(&log->mu);
      log->records = parsed.records;
      log->bytes = static_cast<int64_t>(parsed.good_bytes);
      // a patch budget as good as spent: the next record past it rewrites the log
      log->patch_bytes = parsed.records > 1 ? log->bytes : 0;
      log->base = last.model_state();
    }
    {
      absl::MutexLock l(&mu_);
      bytes_ += static_cast<int64_t>(parsed.good_bytes);
    }
    loaded.records.push_back(std::move(last));
  }
  return loaded;
}

int64_t SessionStore::bytes() const {
  absl::MutexLock l(&mu_);
  return bytes_;
}

int64_t SessionStore::syncs() const {
  absl::MutexLock l(&mu_);
  return syncs_;
}

}  // namespace embert::server
