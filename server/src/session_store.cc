#include "embert/server/session_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"

namespace embert::server {
namespace {

constexpr uint32_t kMagic = 0x53424d45;  // "EMBS" little-endian
constexpr size_t kHeaderBytes = 12;

void PutU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint32_t GetU32(const std::string& in, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return v;
}

uint32_t Crc32(const std::string& bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  const auto* data = reinterpret_cast<const Bytef*>(bytes.data());
  size_t left = bytes.size();
  while (left > 0) {  // crc32 takes a uInt length
    const uInt n = static_cast<uInt>(std::min<size_t>(left, 1u << 30));
    crc = crc32(crc, data, n);
    data += n;
    left -= n;
  }
  return static_cast<uint32_t>(crc);
}

absl::Status WriteAll(int fd, const std::string& bytes, const std::string& path) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return absl::InternalError(absl::StrCat("state_dir: cannot write '", path, "': ", std::strerror(errno)));
    done += static_cast<size_t>(n);
  }
  return absl::OkStatus();
}

std::string ReadWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

std::string FrameRecord(const state::v1::SessionRecord& record) {
  const std::string payload = record.SerializeAsString();
  std::string frame;
  frame.reserve(kHeaderBytes + payload.size());
  PutU32(&frame, kMagic);
  PutU32(&frame, static_cast<uint32_t>(payload.size()));
  PutU32(&frame, Crc32(payload));
  frame += payload;
  return frame;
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
  std::string state;  // the model state after the records read so far
  size_t at = 0;
  while (at < bytes.size()) {
    if (bytes.size() - at < kHeaderBytes) {
      out.error = absl::StrCat("a torn record header at byte ", at);
      break;
    }
    const uint32_t magic = GetU32(bytes, at), length = GetU32(bytes, at + 4), crc = GetU32(bytes, at + 8);
    if (magic != kMagic) {
      out.error = absl::StrCat("no record magic at byte ", at);
      break;
    }
    if (length > kMaxRecordBytes || length > bytes.size() - at - kHeaderBytes) {
      out.error = absl::StrCat("a record at byte ", at, " claims ", length, " bytes, ",
                               bytes.size() - at - kHeaderBytes, " follow");
      break;
    }
    const std::string payload = bytes.substr(at + kHeaderBytes, length);
    if (Crc32(payload) != crc) {
      out.error = absl::StrCat("the record at byte ", at, " fails its checksum");
      break;
    }
    state::v1::SessionRecord record;
    if (!record.ParseFromString(payload) || record.format() != kSessionRecordFormat) {
      out.error = absl::StrCat("the record at byte ", at, " is not a session record of format ", kSessionRecordFormat);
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
    at += kHeaderBytes + length;
  }
  if (out.last.has_value()) out.last->set_model_state(std::move(state));
  out.good_bytes = at;
  return out;
}

absl::StatusOr<std::unique_ptr<SessionStore>> SessionStore::Open(const std::string& dir, Durability durability) {
  const std::string sessions = dir + "/sessions";
  std::error_code ec;
  std::filesystem::create_directories(sessions, ec);
  if (ec) {
    return absl::UnavailableError(absl::StrCat("state_dir: cannot create '", sessions, "': ", ec.message()));
  }
  if (access(sessions.c_str(), W_OK | X_OK) != 0) {
    return absl::UnavailableError(absl::StrCat("state_dir: cannot write to '", sessions, "': ", std::strerror(errno)));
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

void SessionStore::SyncFolder() {
  const int fd = open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  fsync(fd);
  close(fd);
}

void SessionStore::SyncFile(const std::string& path) {
  const int fd = open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return;  // removed since it was written
  fdatasync(fd);
  close(fd);
  absl::MutexLock l(&mu_);
  ++syncs_;
}

absl::Status SessionStore::Rewrite(const std::string& path, const std::string& frame) {
  const std::string tmp = path + ".tmp";
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return absl::InternalError(absl::StrCat("state_dir: cannot create '", tmp, "': ", std::strerror(errno)));
  absl::Status s = WriteAll(fd, frame, tmp);
  // durability = interval syncs nothing before the answer: the rename replaces the log whole
  // (ext4 and xfs flush a file renamed over another first), the interval thread syncs it later
  const bool sync = durability_ == Durability::kStep;
  if (s.ok() && sync && fdatasync(fd) != 0) {
    s = absl::InternalError(absl::StrCat("state_dir: cannot sync '", tmp, "': ", std::strerror(errno)));
  }
  close(fd);
  if (s.ok() && rename(tmp.c_str(), path.c_str()) != 0) {
    s = absl::InternalError(absl::StrCat("state_dir: cannot rename '", tmp, "': ", std::strerror(errno)));
  }
  if (!s.ok()) {
    unlink(tmp.c_str());
    return s;
  }
  if (!sync) return absl::OkStatus();
  SyncFolder();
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
    const bool first = log->records == 0;
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
    if (fd < 0) {
      return absl::InternalError(absl::StrCat("state_dir: cannot open '", path, "': ", std::strerror(errno)));
    }
    absl::Status s = WriteAll(fd, frame, path);
    if (s.ok() && durability_ == Durability::kStep && fdatasync(fd) != 0) {
      s = absl::InternalError(absl::StrCat("state_dir: cannot sync '", path, "': ", std::strerror(errno)));
    }
    close(fd);
    if (!s.ok()) return s;
    if (durability_ == Durability::kStep && first) SyncFolder();  // the new file's name, too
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
    const std::string bytes = ReadWhole(path);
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
