// Durable sessions: embertd's state_dir (docs/operations.md, Durable sessions).
//
// Each session has a log, <state_dir>/sessions/<id>.log, of framed records
// (rpc/record_log.h), the payload being a state::v1::SessionRecord with the session's state after
// an acknowledged step (or its creation). A log starts with a full record;
// each later one carries the byte ranges of the model state that changed
// (the memory slot the step wrote, mostly) and the rest whole. When a log's
// patches together outgrow its full record, or it holds kMaxRecords, it is
// rewritten (to a temporary file, then renamed over it) as one full record of
// the latest state. At start-up the state after the last record whose frame
// and checksum are good restores the session; a torn or corrupt tail is cut
// off, a log with no good record is removed, each with a log line, and
// nothing stops the start-up. The store holds each session's last written
// model state in memory, the base of its next patch.
#ifndef EMBERT_SERVER_SESSION_STORE_H_
#define EMBERT_SERVER_SESSION_STORE_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "embert/state/v1/session_record.pb.h"

namespace embert::server {

inline constexpr uint32_t kSessionRecordFormat = 1;
inline constexpr int kMaxRecords = 1024;

enum class Durability {
  kStep,      // every record is fsynced before the step is answered
  kInterval,  // written before the answer (a crash of the process loses nothing),
              // fsynced every interval (a crash of the machine loses at most that)
};

class SessionStore {
 public:
  // Creates <dir>/sessions if missing. UNAVAILABLE naming the folder when it
  // cannot be created or written.
  static absl::StatusOr<std::unique_ptr<SessionStore>> Open(const std::string& dir, Durability durability);
  ~SessionStore();  // Sync()
  SessionStore(const SessionStore&) = delete;
  SessionStore& operator=(const SessionStore&) = delete;

  // Appends `record` to the log of record.session_id(), creating it: written
  // when this returns, and on disk too under Durability::kStep. A session
  // removed meanwhile is not written again (a step that finishes after its
  // session was closed). INTERNAL naming the file on an I/O error.
  absl::Status Append(state::v1::SessionRecord record);

  // Removes the session's log (close, expiry, a record that cannot be restored).
  void Remove(const std::string& id);

  // Fsyncs the logs written since the last Sync (the interval thread calls it).
  void Sync();

  // What Load found: the latest good record of each log, and a line for each
  // log that was repaired (a bad tail cut off) or removed (no good record).
  struct Loaded {
    std::vector<state::v1::SessionRecord> records;
    std::vector<std::string> repaired, dropped;
  };
  Loaded Load();

  int64_t bytes() const;  // what the logs hold on disk
  int64_t syncs() const;  // fsync calls made (either mode)
  Durability durability() const { return durability_; }
  const std::string& dir() const { return dir_; }

 private:
  struct Log {
    absl::Mutex mu;
    bool removed ABSL_GUARDED_BY(mu) = false;
    int records ABSL_GUARDED_BY(mu) = 0;
    int64_t bytes ABSL_GUARDED_BY(mu) = 0;
    int64_t patch_bytes ABSL_GUARDED_BY(mu) = 0;  // written as patches since the full record
    std::string base ABSL_GUARDED_BY(mu);         // the model state the log holds now
  };

  SessionStore(std::string dir, Durability durability) : dir_(std::move(dir)), durability_(durability) {}
  std::string PathOf(const std::string& id) const;
  std::shared_ptr<Log> LogOf(const std::string& id, bool create);
  // Writes `frame` as the whole of `path` (temporary file, fsync, rename, fsync of the folder).
  absl::Status Rewrite(const std::string& path, const std::string& frame);
  void SyncFile(const std::string& path);

  const std::string dir_;  // <state_dir>/sessions
  const Durability durability_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<Log>> logs_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_set<std::string> dirty_ ABSL_GUARDED_BY(mu_);
  int64_t bytes_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t syncs_ ABSL_GUARDED_BY(mu_) = 0;
};

// One framed record.
std::string FrameRecord(const state::v1::SessionRecord& record);

// Adds to `patch` the ranges where model state `now` differs from `base`.
// Returns false (adding nothing) when the sizes differ or the ranges would
// cover more than half of it (a full record is then as good).
bool MakePatch(const std::string& base, const std::string& now, state::v1::SessionRecord* patch);

// Reads a log's bytes: the state after its last good record (model_state
// whole; nullopt when there is none), in *records how many were good, in
// *good_bytes how far they reach, in *error why reading stopped before the
// end ("" when it did not).
struct ParsedLog {
  std::optional<state::v1::SessionRecord> last;
  int records = 0;
  size_t good_bytes = 0;
  std::string error;
};
ParsedLog ParseLog(const std::string& bytes);

}  // namespace embert::server

#endif  // EMBERT_SERVER_SESSION_STORE_H_
