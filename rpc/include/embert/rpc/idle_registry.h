// What a daemon holds for its clients between calls (embertd's sessions,
// embert-sim's episodes), as one registry:
//
//   - ids: a fresh one is 128 random bits in hex (NewRandomId); a client may
//     propose its own, ALREADY_EXISTS while that id is open;
//   - tenants: every entry belongs to the tenant that created it (auth.h);
//     another tenant's id is NOT_FOUND, the same answer, word for word, as for
//     an id that was never created;
//   - capacity: a count and a byte total, the server's and each tenant's,
//     checked when a slot is taken (Reserve, Insert); RESOURCE_EXHAUSTED
//     names the limit's key and value;
//   - use: Acquire marks an entry busy for the length of a call, Release
//     ends it and may charge the entry's new size; a busy entry never
//     expires;
//   - idle expiry: ExpireIdle drops entries that have gone idle_timeout or
//     longer without a call; afterwards NOT_FOUND says "expired" to the
//     entry's tenant (for the last 4096 expired ids).
//
// IdleRegistry<Entry> is the typed face over IdleRegistryCore; Entry derives
// from IdleEntry. Thread-safe: one mutex guards the bookkeeping; an entry's
// own fields are the caller's to guard (each entry type has its mutex).
#ifndef EMBERT_RPC_IDLE_REGISTRY_H_
#define EMBERT_RPC_IDLE_REGISTRY_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace embert::rpc {

// One registered thing. `id` is set by the registry (Add, Insert) or by the
// caller before Restore; the rest is the caller's before registering.
class IdleEntry {
 public:
  virtual ~IdleEntry() = default;

  std::string id;
  std::string tenant;  // who created it (auth.h); "" without tokens
  absl::Duration idle_timeout;
  absl::Time created;  // set to now by Add and Insert

 private:
  friend class IdleRegistryCore;
  // guarded by the registry's mutex
  absl::Time last_used_;
  int busy_ = 0;               // calls acquired and not yet released
  int64_t charged_bytes_ = 0;  // what the entry counts towards the byte limits
};

// The limits; a per-tenant limit of 0 is the server's.
struct IdleRegistryLimits {
  int max_entries = 1024;
  int64_t max_bytes = int64_t{1} << 62;
  int tenant_max_entries = 0;
  int64_t tenant_max_bytes = 0;
};

// How the messages name the entries and the limits: the config keys follow
// the noun, as embertd's and embert-sim's do (max_sessions,
// max_session_bytes, tenant_max_sessions, tenant_max_session_bytes,
// session_id).
struct IdleRegistryNames {
  // `retry_hint` is appended to ALREADY_EXISTS for a proposed id: what a retry must do.
  IdleRegistryNames(const std::string& noun, const std::string& plural, std::string retry_hint);

  std::string noun;      // "session limit reached: ..."
  std::string plural;    // "... 2 open sessions"
  std::string id_field;  // "session_id \"...\" not found"
  std::string max_entries, max_bytes, tenant_max_entries, tenant_max_bytes;
  std::string retry_hint;
};

// What one tenant holds; its row stays once it has held an entry.
struct IdleTenantUsage {
  int entries = 0;    // registered and reserved
  int64_t bytes = 0;  // charged, reservations included
  uint64_t uses = 0;  // Releases that charged a size, since start-up
};

// A slot taken by Reserve: the tenant and the bytes charged for it.
struct IdleReservation {
  std::string tenant;
  int64_t bytes = 0;
};

class IdleRegistryCore {
 public:
  using Clock = std::function<absl::Time()>;
  IdleRegistryCore(IdleRegistryNames names, IdleRegistryLimits limits, Clock clock);
  IdleRegistryCore(const IdleRegistryCore&) = delete;
  IdleRegistryCore& operator=(const IdleRegistryCore&) = delete;

  // Takes a slot for `tenant`'s entry about to be built, charged
  // max(bytes, the largest size a Release has charged) so that steady-state
  // growth stays inside the byte limits. RESOURCE_EXHAUSTED naming the limit
  // when the count or the bytes, the server's or the tenant's, would pass it.
  // Pair with Add() or Unreserve().
  absl::StatusOr<IdleReservation> Reserve(const std::string& tenant, int64_t bytes = 0);
  void Unreserve(const IdleReservation& slot);

  // Registers `entry` (of slot.tenant) under `id`, or a fresh id when that is
  // empty, in the reserved slot; created and used now. ALREADY_EXISTS when `id`
  // is open, the reservation kept for the caller to give back.
  absl::Status Add(std::shared_ptr<IdleEntry> entry, const IdleReservation& slot, const std::string& id);

  // Reserve and Add at once: ALREADY_EXISTS for an open `id` comes before
  // RESOURCE_EXHAUSTED. Nothing is kept on error.
  absl::Status Insert(std::shared_ptr<IdleEntry> entry, int64_t bytes, const std::string& id);

  // Registers an entry restored after a restart under its own id, charged
  // `bytes`, used now, without checking the limits (it was admitted before).
  // ALREADY_EXISTS for an id already registered.
  absl::Status Restore(std::shared_ptr<IdleEntry> entry, int64_t bytes);

  // For a call of `tenant`: the entry, busy and used now. NOT_FOUND for
  // unknown, removed and expired ids and other tenants'. Pair with Release().
  absl::StatusOr<std::shared_ptr<IdleEntry>> Acquire(const std::string& id, const std::string& tenant);
  // Ends a call: used now; bytes >= 0 charges the entry that size and counts
  // a use of its tenant, bytes < 0 leaves the charge as it was.
  void Release(IdleEntry& entry, int64_t bytes = -1);

  // For reads: the entry and, in *idle, how long it has gone unused. Reading
  // is not a use.
  absl::StatusOr<std::shared_ptr<IdleEntry>> Find(const std::string& id, const std::string& tenant,
                                                  absl::Duration* idle = nullptr);
  // Unregisters the entry; calls that acquired it still complete.
  absl::StatusOr<std::shared_ptr<IdleEntry>> Remove(const std::string& id, const std::string& tenant);

  // Drops the entries not busy and unused for their idle_timeout or longer
  // (destroyed outside the lock); returns their ids.
  std::vector<std::string> ExpireIdle();

  int size() const;       // registered entries, reservations not included
  int64_t bytes() const;  // charged bytes, reservations included
  const IdleRegistryLimits& limits() const { return limits_; }
  absl::flat_hash_map<std::string, IdleTenantUsage> Usage() const;

 private:
  absl::Status CheckRoom(const std::string& tenant, int64_t charge) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status CheckFree(const std::string& id, bool proposed) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Charge(const std::string& tenant, int count, int64_t bytes) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Register(std::shared_ptr<IdleEntry> entry, const std::string& id, int64_t charge)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status NotFound(const std::string& id, const std::string& tenant) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<std::shared_ptr<IdleEntry>> Lookup(const std::string& id, const std::string& tenant) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void RememberExpired(const IdleEntry& e) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const IdleRegistryNames names_;
  const IdleRegistryLimits limits_;
  const Clock clock_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<IdleEntry>> entries_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t total_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t largest_charged_ ABSL_GUARDED_BY(mu_) = 0;
  absl::flat_hash_map<std::string, IdleTenantUsage> tenants_ ABSL_GUARDED_BY(mu_);
  // recently expired ids and their tenants, so that NOT_FOUND can say why
  std::deque<std::string> expired_order_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, std::string> expired_ ABSL_GUARDED_BY(mu_);
};

// The core with Entry in and out; the calls and their contracts are the core's.
template <typename Entry>
class IdleRegistry {
  static_assert(std::is_base_of_v<IdleEntry, Entry>, "Entry must derive from rpc::IdleEntry");

 public:
  using Clock = IdleRegistryCore::Clock;
  IdleRegistry(
      IdleRegistryNames names, IdleRegistryLimits limits, Clock clock = [] { return absl::Now(); })
      : core_(std::move(names), limits, std::move(clock)) {}

  absl::StatusOr<IdleReservation> Reserve(const std::string& tenant, int64_t bytes = 0) {
    return core_.Reserve(tenant, bytes);
  }
  void Unreserve(const IdleReservation& slot) { core_.Unreserve(slot); }
  absl::StatusOr<std::shared_ptr<Entry>> Add(std::shared_ptr<Entry> entry, const IdleReservation& slot,
                                             const std::string& id = "") {
    if (absl::Status s = core_.Add(entry, slot, id); !s.ok()) return s;
    return entry;
  }
  absl::StatusOr<std::shared_ptr<Entry>> Insert(std::shared_ptr<Entry> entry, int64_t bytes,
                                                const std::string& id = "") {
    if (absl::Status s = core_.Insert(entry, bytes, id); !s.ok()) return s;
    return entry;
  }
  absl::Status Restore(std::shared_ptr<Entry> entry, int64_t bytes) {
    return core_.Restore(std::move(entry), bytes);
  }
  absl::StatusOr<std::shared_ptr<Entry>> Acquire(const std::string& id, const std::string& tenant) {
    return Typed(core_.Acquire(id, tenant));
  }
  void Release(Entry& entry, int64_t bytes = -1) { core_.Release(entry, bytes); }
  absl::StatusOr<std::shared_ptr<Entry>> Find(const std::string& id, const std::string& tenant,
                                              absl::Duration* idle = nullptr) {
    return Typed(core_.Find(id, tenant, idle));
  }
  absl::StatusOr<std::shared_ptr<Entry>> Remove(const std::string& id, const std::string& tenant) {
    return Typed(core_.Remove(id, tenant));
  }
  std::vector<std::string> ExpireIdle() { return core_.ExpireIdle(); }

  int size() const { return core_.size(); }
  int64_t bytes() const { return core_.bytes(); }
  const IdleRegistryLimits& limits() const { return core_.limits(); }
  absl::flat_hash_map<std::string, IdleTenantUsage> Usage() const { return core_.Usage(); }

 private:
  // every entry of this registry came in as an Entry
  static absl::StatusOr<std::shared_ptr<Entry>> Typed(absl::StatusOr<std::shared_ptr<IdleEntry>> e) {
    if (!e.ok()) return e.status();
    return std::static_pointer_cast<Entry>(*std::move(e));
  }

  IdleRegistryCore core_;
};

}  // namespace embert::rpc

#endif  // EMBERT_RPC_IDLE_REGISTRY_H_
