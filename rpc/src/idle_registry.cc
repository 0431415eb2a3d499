#include "embert/rpc/idle_registry.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "embert/rpc/server_support.h"

namespace embert::rpc {
namespace {

constexpr size_t kRememberExpired = 4096;

}  // namespace

IdleRegistryNames::IdleRegistryNames(const std::string& noun, const std::string& plural,
                                     std::string retry_hint)
    : noun(noun),
      plural(plural),
      id_field(noun + "_id"),
      max_entries("max_" + plural),
      max_bytes("max_" + noun + "_bytes"),
      tenant_max_entries("tenant_max_" + plural),
      tenant_max_bytes("tenant_max_" + noun + "_bytes"),
      retry_hint(std::move(retry_hint)) {}

IdleRegistryCore::IdleRegistryCore(IdleRegistryNames names, IdleRegistryLimits limits, Clock clock)
    : names_(std::move(names)), limits_(limits), clock_(std::move(clock)) {}

absl::Status IdleRegistryCore::CheckRoom(const std::string& tenant, int64_t charge) const {
  const int used = static_cast<int>(entries_.size()) + reserved_;
  if (used >= limits_.max_entries) {
    return absl::ResourceExhaustedError(absl::StrCat(names_.noun, " limit reached: ", used, " open ",
                                                     names_.plural, ", ", names_.max_entries, " = ",
                                                     limits_.max_entries));
  }
  if (total_bytes_ + charge > limits_.max_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat(names_.noun, " memory limit reached: ", total_bytes_, " bytes held + ", charge,
                     " for a new ", names_.noun, " exceeds ", names_.max_bytes, " = ", limits_.max_bytes));
  }
  // the tenant's own limits, within the server's
  auto it = tenants_.find(tenant);
  const IdleTenantUsage held = it != tenants_.end() ? it->second : IdleTenantUsage{};
  const std::string who = QuotedValue(tenant);
  if (limits_.tenant_max_entries > 0 && held.entries >= limits_.tenant_max_entries) {
    return absl::ResourceExhaustedError(absl::StrCat("tenant ", who, " holds ", held.entries, " open ",
                                                     names_.plural, ", ", names_.tenant_max_entries, " = ",
                                                     limits_.tenant_max_entries));
  }
  if (limits_.tenant_max_bytes > 0 && held.bytes + charge > limits_.tenant_max_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("tenant ", who, " holds ", held.bytes, " bytes + ", charge, " for a new ", names_.noun,
                     " exceeds ", names_.tenant_max_bytes, " = ", limits_.tenant_max_bytes));
  }
  return absl::OkStatus();
}

absl::Status IdleRegistryCore::CheckFree(const std::string& id, bool proposed) const {
  if (!entries_.contains(id)) return absl::OkStatus();
  std::string message = absl::StrCat(names_.id_field, " = ", QuotedValue(id), " is already open");
  if (proposed && !names_.retry_hint.empty()) absl::StrAppend(&message, " (", names_.retry_hint, ")");
  return absl::AlreadyExistsError(message);
}

void IdleRegistryCore::Charge(const std::string& tenant, int count, int64_t bytes) {
  total_bytes_ += bytes;
  IdleTenantUsage& usage = tenants_[tenant];
  usage.entries += count;
  usage.bytes += bytes;
}

void IdleRegistryCore::Register(std::shared_ptr<IdleEntry> entry, const std::string& id, int64_t charge) {
  entry->id = id;
  while (entry->id.empty() || entries_.contains(entry->id)) entry->id = NewRandomId();
  entry->created = entry->last_used_ = clock_();
  entry->charged_bytes_ = charge;
  entries_[entry->id] = std::move(entry);
}

absl::StatusOr<IdleReservation> IdleRegistryCore::Reserve(const std::string& tenant, int64_t bytes) {
  absl::MutexLock l(&mu_);
  const int64_t charge = std::max(bytes, largest_charged_);
  if (absl::Status s = CheckRoom(tenant, charge); !s.ok()) return s;
  Charge(tenant, 1, charge);
  ++reserved_;
  return IdleReservation{tenant, charge};
}

void IdleRegistryCore::Unreserve(const IdleReservation& slot) {
  absl::MutexLock l(&mu_);
  --reserved_;
  Charge(slot.tenant, -1, -slot.bytes);
}

absl::Status IdleRegistryCore::Add(std::shared_ptr<IdleEntry> entry, const IdleReservation& slot,
                                   const std::string& id) {
  absl::MutexLock l(&mu_);
  if (absl::Status s = CheckFree(id, /*proposed=*/true); !s.ok()) return s;
  --reserved_;
  entry->tenant = slot.tenant;
  Register(std::move(entry), id, slot.bytes);
  return absl::OkStatus();
}

absl::Status IdleRegistryCore::Insert(std::shared_ptr<IdleEntry> entry, int64_t bytes,
                                      const std::string& id) {
  absl::MutexLock l(&mu_);
  if (absl::Status s = CheckFree(id, /*proposed=*/true); !s.ok()) return s;
  const int64_t charge = std::max(bytes, largest_charged_);
  if (absl::Status s = CheckRoom(entry->tenant, charge); !s.ok()) return s;
  Charge(entry->tenant, 1, charge);
  Register(std::move(entry), id, charge);
  return absl::OkStatus();
}

absl::Status IdleRegistryCore::Restore(std::shared_ptr<IdleEntry> entry, int64_t bytes) {
  absl::MutexLock l(&mu_);
  if (absl::Status s = CheckFree(entry->id, /*proposed=*/false); !s.ok()) return s;
  largest_charged_ = std::max(largest_charged_, bytes);
  Charge(entry->tenant, 1, bytes);
  entry->last_used_ = clock_();
  entry->charged_bytes_ = bytes;
  const std::string id = entry->id;
  entries_[id] = std::move(entry);
  return absl::OkStatus();
}

absl::Status IdleRegistryCore::NotFound(const std::string& id, const std::string& tenant) const {
  const std::string shown = QuotedValue(id);
  // another tenant's expired id is as unknown as one never created
  if (auto it = expired_.find(id); it != expired_.end() && it->second == tenant) {
    return absl::NotFoundError(absl::StrCat(names_.id_field, " ", shown, " expired after its idle timeout"));
  }
  return absl::NotFoundError(
      absl::StrCat(names_.id_field, " ", shown, " not found (never created or closed)"));
}

absl::StatusOr<std::shared_ptr<IdleEntry>> IdleRegistryCore::Lookup(const std::string& id,
                                                                    const std::string& tenant) const {
  auto it = entries_.find(id);
  if (it == entries_.end() || it->second->tenant != tenant) return NotFound(id, tenant);
  return it->second;
}

absl::StatusOr<std::shared_ptr<IdleEntry>> IdleRegistryCore::Acquire(const std::string& id,
                                                                     const std::string& tenant) {
  absl::MutexLock l(&mu_);
  absl::StatusOr<std::shared_ptr<IdleEntry>> e = Lookup(id, tenant);
  if (!e.ok()) return e;
  (*e)->busy_++;
  (*e)->last_used_ = clock_();
  return e;
}

void IdleRegistryCore::Release(IdleEntry& entry, int64_t bytes) {
  absl::MutexLock l(&mu_);
  entry.busy_--;
  entry.last_used_ = clock_();
  if (bytes < 0) return;
  largest_charged_ = std::max(largest_charged_, bytes);
  tenants_[entry.tenant].uses++;
  // only entries still registered count towards the totals
  auto it = entries_.find(entry.id);
  if (it != entries_.end() && it->second.get() == &entry) {
    Charge(entry.tenant, 0, bytes - entry.charged_bytes_);
    entry.charged_bytes_ = bytes;
  }
}

absl::StatusOr<std::shared_ptr<IdleEntry>> IdleRegistryCore::Find(const std::string& id,
                                                                  const std::string& tenant,
                                                                  absl::Duration* idle) {
  absl::MutexLock l(&mu_);
  absl::StatusOr<std::shared_ptr<IdleEntry>> e = Lookup(id, tenant);
  if (e.ok() && idle != nullptr) *idle = clock_() - (*e)->last_used_;
  return e;
}

absl::StatusOr<std::shared_ptr<IdleEntry>> IdleRegistryCore::Remove(const std::string& id,
                                                                    const std::string& tenant) {
  absl::MutexLock l(&mu_);
  absl::StatusOr<std::shared_ptr<IdleEntry>> e = Lookup(id, tenant);
  if (!e.ok()) return e;
  entries_.erase(id);
  Charge((*e)->tenant, -1, -(*e)->charged_bytes_);
  return e;
}

void IdleRegistryCore::RememberExpired(const IdleEntry& e) {
  expired_order_.push_back(e.id);
  expired_[e.id] = e.tenant;
  if (expired_order_.size() > kRememberExpired) {
    expired_.erase(expired_order_.front());
    expired_order_.pop_front();
  }
}

std::vector<std::string> IdleRegistryCore::ExpireIdle() {
  std::vector<std::string> gone;
  std::vector<std::shared_ptr<IdleEntry>> dropped;  // destroyed after the lock is released
  absl::MutexLock l(&mu_);
  const absl::Time now = clock_();
  for (auto it = entries_.begin(); it != entries_.end();) {
    const IdleEntry& e = *it->second;
    if (e.busy_ == 0 && now - e.last_used_ >= e.idle_timeout) {
      gone.push_back(it->first);
      Charge(e.tenant, -1, -e.charged_bytes_);
      RememberExpired(e);
      dropped.push_back(std::move(it->second));
      entries_.erase(it++);
    } else {
      ++it;
    }
  }
  return gone;
}

int IdleRegistryCore::size() const {
  absl::MutexLock l(&mu_);
  return static_cast<int>(entries_.size());
}

int64_t IdleRegistryCore::bytes() const {
  absl::MutexLock l(&mu_);
  return total_bytes_;
}

absl::flat_hash_map<std::string, IdleTenantUsage> IdleRegistryCore::Usage() const {
  absl::MutexLock l(&mu_);
  return tenants_;
}

}  // namespace embert::rpc
