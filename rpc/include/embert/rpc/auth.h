// Bearer tokens and tenants, shared by embertd and embert-sim.
//
// An operator lists tenants in a tokens file, one a line, as the hex SHA-256
// of each tenant's token (the tokens themselves are never stored):
//
//   # NAME SHA256HEX
//   alice 2bd806c97f0e00af1a1fc3328fa763a9269723c8db8fac4f93af71db186d6e90
//
// A client sends `authorization: Bearer TOKEN` metadata on every call; the
// daemon hashes the token and looks its digest up. Every session and episode
// belongs to the tenant that created it. Without a tokens file every call is
// the anonymous tenant "" and nothing is checked.
#ifndef EMBERT_RPC_AUTH_H_
#define EMBERT_RPC_AUTH_H_

#include <grpcpp/support/string_ref.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"

namespace embert::rpc {

// The 64 lower-case hex digits of SHA-256(data).
std::string Sha256Hex(const std::string& data);

// Tenant names: 1 to 64 of [A-Za-z0-9._-].
inline constexpr size_t kMaxTenantName = 64;

// One tenant of a tokens file.
struct TenantToken {
  std::string name;
  std::string sha256_hex;  // 64 lower-case hex digits
};

// Parses a tokens file's text (`origin` names it in errors). INVALID_ARGUMENT
// naming the line for a malformed line, a bad name or digest, a duplicate
// name or a duplicate digest (two tenants with one token).
absl::StatusOr<std::vector<TenantToken>> ParseTokensFile(const std::string& text, const std::string& origin);

// Maps a call's metadata to its tenant. Thread-safe; Reload() swaps the table
// atomically (calls in progress keep the tenant they were given).
class Authenticator {
 public:
  // Reads and parses `path`; its errors as ParseTokensFile's, NOT_FOUND when
  // the file cannot be read.
  static absl::StatusOr<std::unique_ptr<Authenticator>> Load(const std::string& path);

  // Re-reads the file. On an error the table in use is kept and the error
  // returned. The number of tenants after the reload in *tenants.
  absl::Status Reload(int* tenants = nullptr);

  // The tenant whose token the `authorization: Bearer TOKEN` entry carries.
  // UNAUTHENTICATED, without echoing the token, when the entry is missing, is
  // not a bearer token or names no tenant.
  absl::StatusOr<std::string> Authenticate(
      const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) const;

  int size() const;
  const std::string& path() const { return path_; }

 private:
  explicit Authenticator(std::string path) : path_(std::move(path)) {}
  absl::StatusOr<absl::flat_hash_map<std::string, std::string>> Read() const;

  const std::string path_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::string> by_digest_ ABSL_GUARDED_BY(mu_);  // digest -> tenant
};

}  // namespace embert::rpc

#endif  // EMBERT_RPC_AUTH_H_
